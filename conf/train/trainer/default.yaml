n_jobs: -1             # feature extraction processes (-1: all cores)
num_threads: 2         # torch / boosting threads
progress: true
device: cpu            # CNN: cpu | cuda | auto (cuda when torch sees a GPU); boosting: CPU only
