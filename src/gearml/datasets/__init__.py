"""Datasets: labelled simulated recordings, from a config to files on disk and back.

Data flows design -> generation -> store -> splits:

- :mod:`gearml.datasets.design`: expand a ``generate`` config into one validated spec per
  recording (``build_design``, ``spec_input``, ``ConfigError``).
- :mod:`gearml.datasets.generation`: simulate the specs in parallel shards, resumably, with a
  content hash (``generate``, ``simulate_shard``); the job of ``python -m gearml.generate``.
- :mod:`gearml.datasets.store`: the on-disk layout, atomic writes, ``content_hash``,
  ``open_dataset`` / ``Dataset`` (memory-mapped shards).
- :mod:`gearml.datasets.config`: the ``data`` config group as typed objects (``DataConfig``,
  ``SplitConfig``).
- :mod:`gearml.datasets.splits`: splits that cannot leak (``assign_splits``,
  ``check_no_leak``, ``split_by_file``).
"""
