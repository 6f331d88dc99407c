# @package _global_
stage: health
