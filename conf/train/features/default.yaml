# Analysis windows (null: the whole recording); every window keeps its recording's split.
window_s: null
hop_s: null
# TSA angle reference: tach = once-per-revolution tach marks (a speed wobble within a
# revolution smears the TSA); speed = the speed channel integrated with 64 marks a
# revolution (needs an encoder-grade speed channel; the simulator's is exact)
tsa_angle: tach
image:                 # CNN input: Kaiser(256, beta 5) STFT -> fixed-size dB image
  kind: stft           # stft | tsa_residual (whitened TSA residual, angle x order, dB re noise)
  n_freq: 64
  n_time: 64
  f_min_hz: 0.0
  f_max_hz: null       # null: Nyquist
  window_len: 256
  beta: 5.0
  dynamic_range_db: 80.0
# true: add each recording's statistics against its own unit's healthy baseline (units
# designs, boosting): the model then serves the baseline-relative task
baseline: false
# true (units designs): add the learned matched-subspace statistics of the tooth's mesh
# modulation (gearml.features.modulation), fitted on the training units' pitted recordings:
# with baseline: true against each unit's baseline (rel_mod_*, rel_mf_*) and on the recording's
# own TSA residual (tsa_mod_*, tsa_mf_*); with baseline: false (a cold model) the tsa_ ones
# only, the subspace fitted on the training recordings' own residuals
modulation: false
