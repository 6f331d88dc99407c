# A wider moving average: a preset of the template's own kind (smoother=wide).
defaults:
  - moving_average
  - _self_
window: 15
