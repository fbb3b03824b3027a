<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="1" failures="0">
  <testsuite name="function-g" tests="1" failures="0">
    <testcase classname="function-g" name="mean of y at least 0.95">
      <system-out>mean of y = 1.00013 (limit at least 0.95; 0 failed samples counted as -inf)</system-out>
    </testcase>
  </testsuite>
</testsuites>
