"""Images of a design: a pinhole camera, ray-cast visibility and per-vertex colour."""
