"""Training RegionGrasp-CVAE: run configs (`config`), the grasp dataset format (`dataset`),
checkpoints (`checkpoint`), the hand layer's training view (`handspec`), the training loop
(`loop`, `regiongrasp train`) and Point-MAE pretraining (`pretrain`, `regiongrasp pretrain`)."""
