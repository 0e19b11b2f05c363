"""Golden vectors for other implementations (see README.md in this folder)."""
