<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="6" failures="3">
  <testsuite name="compare-sampled" tests="6" failures="3">
    <testcase classname="compare-sampled" name="change of p95 of slip_time_s: at most 0.005 s at 95 % confidence">
      <failure message="value 0.02131710790087805 against limit 0.005">p95 of slip_time_s: baseline 1.91485, candidate 1.92838 s; change 0.0135383 s, paired bootstrap bounds at 95 %: [0.00624085, 0.0213171]</failure>
    </testcase>
    <testcase classname="compare-sampled" name="change of p95 of engine_dip_rpm: at most 10 rpm at 95 % confidence">
      <system-out>p95 of engine_dip_rpm: baseline 293.992, candidate 118.068 rpm; change -175.925 rpm, paired bootstrap bounds at 95 %: [-186.935, -168.207]</system-out>
    </testcase>
    <testcase classname="compare-sampled" name="change of P(jerk_peak_m_s3 &gt; 10): at most 0.01 at 95 % confidence">
      <failure message="value 0.45 against limit 0.01">P(jerk_peak_m_s3 &gt; 10): baseline 0/2000, candidate 863/2000; 863 samples exceed only in the candidate, 0 only in the baseline; change 0.4315, paired bootstrap bounds at 95 %: [0.414, 0.45]</failure>
    </testcase>
    <testcase classname="compare-sampled" name="change of p95 of lurch_m_s2: at most 0.5 m/s² at 95 % confidence">
      <failure message="value 17.276830553733298 against limit 0.5">p95 of lurch_m_s2: baseline 0.513154, candidate 17.6421 m/s²; change 17.129 m/s², paired bootstrap bounds at 95 %: [17.0142, 17.2768]</failure>
    </testcase>
    <testcase classname="compare-sampled" name="change of mean of friction_energy_j: at most 130 J at 95 % confidence">
      <system-out>mean of friction_energy_j: baseline 13351.8, candidate 12490.2 J; change -861.573 J, paired bootstrap bounds at 95 %: [-886.593, -836.216]</system-out>
    </testcase>
    <testcase classname="compare-sampled" name="newly failed samples: at most 0">
      <system-out>0 samples fail in the candidate only, 0 in the baseline only</system-out>
    </testcase>
  </testsuite>
</testsuites>
