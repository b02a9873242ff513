"""Precomputation: Embree visibility, per-vertex diffuse transfer, and its on-disk cache."""
