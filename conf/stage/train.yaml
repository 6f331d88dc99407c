# @package _global_
stage: train
