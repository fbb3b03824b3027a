<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="6" failures="1">
  <testsuite name="compare-controllers" tests="6" failures="1">
    <testcase classname="compare-controllers" name="change of p95 of slip_time_s: at most 0.005 s at 95 % confidence">
      <system-out>p95 of slip_time_s: baseline 1.952, candidate 1.91435 s; change -0.037648 s, paired bootstrap bounds at 95 %: [-0.0437771, -0.0302886]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="change of p95 of engine_dip_rpm: at most 10 rpm at 95 % confidence">
      <failure message="value 265.0598565316082 against limit 10">p95 of engine_dip_rpm: baseline 36.8163, candidate 294.511 rpm; change 257.695 rpm, paired bootstrap bounds at 95 %: [249.002, 265.06]</failure>
    </testcase>
    <testcase classname="compare-controllers" name="change of P(jerk_peak_m_s3 &gt; 10): at most 0.01 at 95 % confidence">
      <system-out>P(jerk_peak_m_s3 &gt; 10): baseline 1340/2000, candidate 0/2000; 0 samples exceed only in the candidate, 1340 only in the baseline; change -0.67, paired bootstrap bounds at 95 %: [-0.687, -0.6525]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="change of p95 of lurch_m_s2: at most 0.5 m/s² at 95 % confidence">
      <system-out>p95 of lurch_m_s2: baseline 3.22253, candidate 0.509831 m/s²; change -2.7127 m/s², paired bootstrap bounds at 95 %: [-2.75434, -2.68537]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="change of mean of friction_energy_j: at most 130 J at 95 % confidence">
      <system-out>mean of friction_energy_j: baseline 13860.8, candidate 13353.7 J; change -507.07 J, paired replicate bounds at 95 %: [-513.7, -500.439]</system-out>
    </testcase>
    <testcase classname="compare-controllers" name="newly failed samples: at most 0">
      <system-out>0 samples fail in the candidate only, 0 in the baseline only</system-out>
    </testcase>
  </testsuite>
</testsuites>
