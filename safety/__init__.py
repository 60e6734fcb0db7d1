"""safety package (see README)."""
