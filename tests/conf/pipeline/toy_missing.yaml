name: toy_missing
stages:
  detect: toy.judge
