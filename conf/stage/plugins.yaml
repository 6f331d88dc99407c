# @package _global_
stage: plugins
