# @package _global_
# Features for training on local worker processes, trainer.n_jobs of them (the default).
# executor=local / executor=dask: the executors of generate (conf/generate/executor).
executor: null
