name: toy_rules
k: 3
