"""Data: dataset design, on-disk datasets, and (later) readers for recordings."""
