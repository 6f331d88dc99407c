# standardisation + k nearest neighbours
name: knn
n_neighbors: 5
weights: uniform
