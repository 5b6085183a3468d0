"""Egomotion from a 3D time-of-flight camera (thesis chapter 3, appendix B).

Modules: ``neural_gas`` and ``som`` (vector quantisation of a point cloud into a codebook,
appendix B.1-B.2) and ``evolution_strategy`` (planar registration of consecutive codebooks by a
(mu/rho + lambda)-ES, section 3.2.3 and appendix B.3).
"""
