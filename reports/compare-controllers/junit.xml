<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="6" failures="1">
  <testsuite name="compare-controllers" tests="6" failures="1">
    <testcase classname="compare-controllers" name="change of p95 of slip_time_s: at most 0.005 s at 95 % confidence">
      <system-out>p95 of slip_time_s: baseline 1.95223, candidate 1.91485 s; change -0.0373885 s, paired bootstrap bounds at 95 %: [-0.0426352, -0.031113]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="change of p95 of engine_dip_rpm: at most 10 rpm at 95 % confidence">
      <failure message="value 268.6825318026497 against limit 10">p95 of engine_dip_rpm: baseline 36.7335, candidate 293.992 rpm; change 257.259 rpm, paired bootstrap bounds at 95 %: [249.462, 268.683]</failure>
    </testcase>
    <testcase classname="compare-controllers" name="change of P(jerk_peak_m_s3 &gt; 10): at most 0.01 at 95 % confidence">
      <system-out>P(jerk_peak_m_s3 &gt; 10): baseline 1329/2000, candidate 0/2000; 0 samples exceed only in the candidate, 1329 only in the baseline; change -0.6645, paired bootstrap bounds at 95 %: [-0.682, -0.6465]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="change of p95 of lurch_m_s2: at most 0.5 m/s² at 95 % confidence">
      <system-out>p95 of lurch_m_s2: baseline 3.24054, candidate 0.513154 m/s²; change -2.72739 m/s², paired bootstrap bounds at 95 %: [-2.77036, -2.69474]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="change of mean of friction_energy_j: at most 130 J at 95 % confidence">
      <system-out>mean of friction_energy_j: baseline 13862.7, candidate 13351.8 J; change -510.86 J, paired bootstrap bounds at 95 %: [-541.433, -480.494]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="newly failed samples: at most 0">
      <system-out>0 samples fail in the candidate only, 0 in the baseline only</system-out>
    </testcase>
  </testsuite>
</testsuites>
