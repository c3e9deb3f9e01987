"""Training RegionGrasp-CVAE: run configs (`config`), the grasp dataset format (`dataset`),
checkpoints (`checkpoint`), the hand layer's training view (`handspec`), the run plumbing both
loops share (`run`: run folder, resume, signals, log, progress, schedule), the training loop
(`loop`, `regiongrasp train`) and Point-MAE pretraining (`pretrain`, `regiongrasp pretrain`)."""
