# @package _global_
stage: acquire
