"""robodiag ML plugin: diagnosis features, swappable classifiers, train / evaluate / diagnose."""
