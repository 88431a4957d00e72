# Features for training on Dask (as generate executor=dask): address tcp://host:8786 of a
# running scheduler, or null to start a LocalCluster of n_workers single-threaded processes.
kind: dask
n_jobs: -1
address: null
n_workers: 2
