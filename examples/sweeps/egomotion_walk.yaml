# The ES with median and mean fitness (figure 3.8) and 100 / 400 codevectors (figure 3.9,
# table 3.2) in rooms 125 and 126, clockwise. quick: the first 12 frames of each walk.
#   cinav sweep examples/sweeps/egomotion_walk.yaml --out runs/egomotion --workers 2
experiment: egomotion-walk
quick: true
grid:
  room: [125, 126]
  fitness: [median, mean]
  codebook: [100, 400]
fixed:
  walk: cw
  method: es
