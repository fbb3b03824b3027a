<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="4" failures="0">
  <testsuite name="launch-robustness" tests="4" failures="0">
    <testcase classname="launch-robustness" name="p95 of slip_time_s at most 2.2">
      <system-out>p95 of slip_time_s = 1.91435 s (limit at most 2.2; 0 failed samples counted as +inf)</system-out>
    </testcase>
    <testcase classname="launch-robustness" name="P(jerk_peak_m_s3 &gt; 10) at most 1 % at 95 % confidence">
      <system-out>0 of 2000 samples exceed 10 (failed samples included); upper 95 % bound 0.00149674 against 0.01</system-out>
    </testcase>
    <testcase classname="launch-robustness" name="p95 of engine_dip_rpm at most 400">
      <system-out>p95 of engine_dip_rpm = 294.511 rpm (limit at most 400; 0 failed samples counted as +inf)</system-out>
    </testcase>
    <testcase classname="launch-robustness" name="P(failure) at most 1 % at 95 % confidence">
      <system-out>0 of 2000 samples failed; upper 95 % bound 0.00149674 against 0.01</system-out>
    </testcase>
  </testsuite>
</testsuites>
