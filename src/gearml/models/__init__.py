"""Models: trivial baselines, gradient boosting on scalar features, a CNN on images."""
