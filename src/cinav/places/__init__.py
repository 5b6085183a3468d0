"""Topological visual localisation and mapping: thesis chapter 2 (in progress).

So far the appearance baselines used to check the simulated walks (:mod:`.baselines`).
"""
