# @package _global_
# demo_units with ISO 1328 class 3-6 gear deviations per unit (issue #14's error model) at
# 11.9 N m: what manufacturing deviations and tooth separation do to baseline-relative
# monitoring (README, "Units and baseline-relative monitoring").
defaults:
  - demo_units
  - override /errors: iso1328
name: demo_units_errors
operating:
  torques_nm: [11.9]
errors:
  pinion_grade: [3, 6]
  wheel_grade: [3, 6]
