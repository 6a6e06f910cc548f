# @package _global_
# quantization study, point preset_signed: the signed preset: five bearing levels with their sign (3840 states)
defaults:
- {override /quantization: signed}
