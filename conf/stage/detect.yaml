# @package _global_
stage: detect
