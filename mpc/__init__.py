"""mpc package (see README)."""
