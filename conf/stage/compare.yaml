# @package _global_
stage: compare
