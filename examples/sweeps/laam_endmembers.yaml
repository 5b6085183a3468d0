# Endmembers from the LAAM matrix (thesis A.3), 5–30 of them as in table 2.6, on two mixtures.
#   cinav sweep examples/sweeps/laam_endmembers.yaml --out runs/laam
experiment: laam-endmembers
quick: true
grid:
  n_endmembers: [5, 10, 15, 20, 25, 30]
  data_seed: [0, 1]
