# Two principal components, each with its own Xbar-R chart and rules.
name: pca
n_components: 2
explained_variance: null
