"""File formats: project files, meshes and HDR images."""
