"""The environments' tests draw off screen: matplotlib's Agg backend, so "human" never waits."""

import matplotlib

matplotlib.use("Agg")
