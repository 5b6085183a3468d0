# Landmark recognition on simulated optical walk 1 (thesis 2.4): convex coordinates on EIHA
# endmembers for three α (tables 2.1, 2.4, 2.5), 1-NN and 3-NN. quick: the first 80 frames
# of travels 1 (training) and 2 (test). features: pca or laam for tables 2.2–2.3 and 2.6.
#   cinav sweep examples/sweeps/places_recognition.yaml --out runs/places
# --config FILE adds fixed values under this spec's (e.g. a JSON {"walk": 4, "seed": 1} is
# ignored for walk, given here, and fixes seed); runs/places/spec.yaml repeats the run.
experiment: places-recognition
quick: true
grid:
  alpha: [1.5, 2.0, 3.0]
  k: [1, 3]
fixed:
  walk: 1
  features: convex
