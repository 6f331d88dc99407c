# Statistics of every channel of the operations (any labelled Recording, e.g. real force logs).
name: signal_features
stats_channels: [all]
stats: [mean, var, min, max]
