# Features for training on local worker processes (as generate executor=local); n_jobs: -1 = all cores.
kind: local
n_jobs: -1
address: null
n_workers: 2
