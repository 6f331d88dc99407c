# PCA keeping two components
defaults:
  - pca
  - _self_
n_components: 2
