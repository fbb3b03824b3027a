<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="2" failures="0">
  <testsuite name="function-ishigami" tests="2" failures="0">
    <testcase classname="function-ishigami" name="mean of y at most 3.6">
      <system-out>mean of y = 3.50016 (limit at most 3.6; 0 failed samples counted as +inf)</system-out>
    </testcase>
    <testcase classname="function-ishigami" name="P(y &gt; 12) at most 5 % at 95 % confidence">
      <system-out>138 of 8192 samples exceed 12 (failed samples included); upper 95 % bound 0.0182767 against 0.05</system-out>
    </testcase>
  </testsuite>
</testsuites>
