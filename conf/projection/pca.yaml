# PCA of the normalised normal data; the paper charts one component.
name: pca
n_components: 1
explained_variance: null   # e.g. 0.9: fewest components explaining 90 % (overrides n_components)
