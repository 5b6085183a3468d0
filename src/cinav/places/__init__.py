"""Topological visual localisation and mapping: thesis chapter 2.

Modules (pure: arrays in, arrays out; no files):

- :mod:`.view_memory` — dual-LHAM view memories (2.3): binarisation, per-view (M, W) pairs,
  luminosity gating, the XOR rule, fixed-spacing and unsupervised maps, staircases;
  :mod:`.protocol_lham` runs the 2.3 protocol on a walk.
- :mod:`.landmarks` — landmark positions along a path, nearest-landmark ground truth, the
  k-NN landmark classifier; :mod:`.protocol_convex` — tables 2.1–2.6 (PCA, EIHA convex
  coordinates, LAAM endmembers).
- :mod:`.online` — on-line EIHA landmark selection on DCT features (2.5);
  :mod:`.filters` — the voting filter and a SeqSLAM-style sequence filter;
  :mod:`.protocol_online` — tables 2.7–2.8.
- :mod:`.features` — DCT, pixels and the illumination-robust patch-normalised and HOG
  features; :mod:`.baselines` and :mod:`.realism` — the simple baselines and the realism
  check of simulated walks.
- :mod:`.evaluate` — one entry point, ``evaluate_traversals``, for every method on
  frame-aligned traversals (what ``cinav places evaluate`` calls).
"""
