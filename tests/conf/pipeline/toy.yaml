name: toy
stages:
  acquire: toy.make
  baseline: toy.double
  detect: toy.judge
  train: toy.fail
