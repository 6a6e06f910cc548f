# @package _global_
# quantization study, point preset_fine: the fine preset: 3 sonar, 4 distance, 7 signed bearing levels (183,708 states)
defaults:
- {override /quantization: fine}
