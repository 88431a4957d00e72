# python -m gearml.predict input=PATH_OR_GLOB [model_uri=...] [grader_uri=...] [output=...]
defaults:
  - hydra: default
  - _self_

input: null                 # a file, a folder (recursive) or a glob
model_uri: models:/gearml-detector@champion   # also models:/NAME/VERSION, runs:/ID/detector, a folder
grader_uri: null            # optional, e.g. models:/gearml-grader@champion
output: predictions.parquet # .parquet or .csv; resumed unless overwrite=true
overwrite: false
checkpoint_every: 50        # files between atomic rewrites of the output
channels:
  acceleration: 0           # vibration channel: name or index among the numeric channels
  tach: null                # once-per-revolution tach channel (volts), name or index
  speed: null               # pinion speed channel (rpm), name or index
fs_hz: null                 # sampling rate when the file carries none
fs_policy: strict           # strict: file and fs_hz must agree (0.1 %); file or config: which wins
resample: false             # resample recordings whose rate differs from the model's training rate
speed_rpm: null             # nominal pinion speed when there is no tach/speed channel
manifest: null              # CSV/Parquet sidecar: file, fs_hz, speed_rpm, torque_nm per file
min_samples: 256
large_file_bytes: 268435456 # files above this (256 MiB), any format, are streamed: read slice by
                            # slice and checked block by block (gearml.io.streaming); 0: never
spool_dir: null             # streamed text (CSV/TSV/TXT, gzip), compressed NPZ and Parquet with huge
                            # row groups are spooled here as float64 (8 B/sample/channel of disk),
                            # deleted after each file; null: the system temp folder
chunk_files: 8              # files per task
plots: false                # true: a spectrogram with the verdict per file in <output>_plots/
threads_per_worker: 1       # torch + OpenMP/BLAS threads per process scoring files: 1 keeps
                            # workers x threads <= cores (2 torch threads swung 23-105 rec/s on a
                            # busy machine, 1 held 98-110)
executor:
  kind: local               # local worker processes, or dask
  n_jobs: -1                # local: -1 = all cores
  address: null             # dask: tcp://scheduler:8786, or null for a LocalCluster
  n_workers: 2              # dask LocalCluster size
# a baseline-relative model (card monitoring: baseline) compares each file with the machine's
# healthy baseline: a folder/glob of its first healthy recordings, or a table (.csv/.parquet:
# file[, fs_hz, speed_rpm, torque_nm]); grouped by operating point (speed within 5 %)
baseline: null
progress: true
data_root: data             # where the default MLflow store lives
tracking_uri: null          # null: $MLFLOW_TRACKING_URI, else sqlite:///<abs data_root>/mlflow.db

hydra:
  job:
    name: predict
  help:
    app_name: gearml.predict
    header: |
      python -m gearml.predict input=PATH_OR_GLOB [model_uri=URI] [grader_uri=URI] [output=FILE]

      Batch inference on recordings (CSV, gzip CSV, WAV, MAT v5, TDMS, NPY/NPZ, Parquet).
      One row per file: status ok/error with the reason and message (bad files are
      reported and skipped, never dropped), P(faulty), verdict, grade probabilities, the
      sampling rate and speed used and where they came from, model URIs and versions.
      Output written atomically and resumed on re-run (overwrite=true starts afresh).
      Files above large_file_bytes (256 MiB) are streamed, any format: memory is bounded
      by a block, not the file (text is spooled to spool_dir; MAT v5 loads one variable).
      Exit codes: 0 all files processed, 1 some files failed (rows written), 2 usage error
      (also when the first 3 files all lack the same setting: a rate, a speed, a channel).

      Examples (channels by name or by index among the numeric columns):
        input=rig/ channels.acceleration=accel channels.tach=tach fs_hz=25600   # CSV with a tach, 25.6 kHz
        input=rig/ channels.acceleration=0 speed_rpm=300 fs_hz=10000            # no tach: nominal speed
        input=rig/ channels.acceleration=a1 channels.speed=rpm                  # a speed channel (rpm)
        input=run.wav resample=true                                             # the WAV header rate, resampled
        input=rig/ manifest=files.csv        # per file: file, fs_hz, speed_rpm, torque_nm
        model_uri=models:/gearml-detector@candidate   # before any champion exists; promote with
                                             # python -m gearml.registry promote gearml-detector @candidate

      Columns: status, error_reason, error; p_faulty, faulty, threshold, grade, p_grade_*;
      fs_hz (the file's rate), model_fs_hz (the rate the model saw), resampled; speed_rpm,
      speed_source; mesh_line_db; warnings (;-separated) and warning_details.
      Which tooth, for a file called faulty: faulty_tooth (pinion tooth k = the k-th tooth to
      enter the mesh after the tach's once-per-revolution mark passes, k = 0 entering as it
      passes; on the gear body the count runs against the rotation), faulty_tooth_angle_deg
      (pinion angle of the event, degrees from the mark in the direction of rotation),
      faulty_tooth_score (z-score of the energy in that tooth's window, the mesh period
      centred one mesh period after its engagement), faulty_tooth_runner_up and its score,
      tooth_scores (every tooth's z, tooth 0 first, ;-separated), faulty_tooth_method
      (baseline: against baseline=; subspace: the same, scored by the learned modulation
      subspace a features.modulation model carries; residual: the TSA alone, which a real
      gear's own pitch errors can fool) and faulty_tooth_reason when no tooth is named: not_faulty, no_tach
      (no tach channel: no angle origin, no guess), too_short (< 2 revolutions). plots=true
      adds <file>_tooth.png: the TSA with the tooth windows and the named tooth. A warned row is
      scored, but the model did not see such a file in training:
        speed_out_of_range     speed outside the training speeds (+-5 %), e.g. 1800 rpm on a
                               100-500 rpm model (the model card holds the training ranges)
        torque_out_of_range    the manifest's torque outside the training torques (+-5 %)
        fs_out_of_range        the file's rate is not the model's (resampled: another sensor chain)
        shorter_than_training  a whole-recording model given a file shorter than its training ones
        no_mesh_lines          the mesh harmonics of the model's pinion at the speed used stand
                               less than 5 dB above the neighbouring spectrum (mesh_line_db):
                               noise, a dead or wrong channel; no model's verdict holds there
    template: |    # predict has no config groups: no groups section
      ${hydra.help.header}
      == Config (defaults) ==
      $CONFIG
