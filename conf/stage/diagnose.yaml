# @package _global_
stage: diagnose
