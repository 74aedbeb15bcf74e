"""The Hierarchical Fingertip Space: fingertip units from a cloud, their agglomerative
hierarchy, the multilevel stochastic hill climbing over it, and the flat and random
baselines."""
