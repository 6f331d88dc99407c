# @package _global_
stage: react
