"""C code export of the estimation and the pose solve (issue 13)."""
