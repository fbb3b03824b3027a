<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="1" failures="0">
  <testsuite name="tune-decoupling-revalidation" tests="1" failures="0">
    <testcase classname="tune-decoupling-revalidation" name="change of p95 of engine_dip_rpm: at most -100 rpm at 95 % confidence">
      <system-out>p95 of engine_dip_rpm: baseline 293.155, candidate 140.171 rpm; change -152.985 rpm, paired bootstrap bounds at 95 %: [-161.495, -140.625]</system-out>
    </testcase>
  </testsuite>
</testsuites>
