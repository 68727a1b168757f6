"""The arm as URDF, for RViz, MeshCat and any URDF tool."""
