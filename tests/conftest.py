"""Test configuration: headless plotting."""

import matplotlib

matplotlib.use("Agg")
