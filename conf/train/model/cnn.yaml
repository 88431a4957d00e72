name: cnn
family: cnn
channels: [8, 16, 32, 64]
dropout: 0.2
lr: 0.002
weight_decay: 0.0001
batch_size: 64
epochs: 40
patience: 6            # epochs without a better validation score
select_on: val_auroc    # keep the epoch with the best validation detection AUROC (ties: lower loss)
area_weight: 10.0
standardize: true       # standardise each image (raw spectrograms carry the sensor gain)
global_pool: avg        # avg | max (max: a fault confined to a few cells of the image)
# P(faulty) calibrated on the validation split, inside the logged detector: none | sigmoid |
# isotonic | auto (the map with the lowest out-of-fold Brier score over folds of validation units)
calibration: sigmoid
