# EIHA's endmember count against α (thesis A.4: α = 5 → 10–14, α = 6 → 7–9 endmembers),
# three random first endmembers each, on a 230-d linear mixture of 8 endmembers.
#   cinav sweep examples/sweeps/eiha_count.yaml --out runs/eiha_count
experiment: eiha-count
quick: true
grid:
  alpha: [1, 2, 3, 4, 5, 6]
  seed: [0, 1, 2]
