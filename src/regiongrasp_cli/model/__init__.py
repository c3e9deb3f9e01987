"""The RegionGrasp-CVAE networks: O-Enc (+ Point-MAE), Condition Region Encoder, H-Enc, HOI
encoder, CVAE encoder/decoder. Configs (and their TOML codec) in `config`, pure losses in
`losses`, weights on disk in `weights`, a trained model from its weights in `load`."""

from regiongrasp_cli.model.config import ModelConfig
from regiongrasp_cli.model.cvae import CVAEOutput, DecodedHand, RegionGraspCVAE

__all__ = ["ModelConfig", "RegionGraspCVAE", "CVAEOutput", "DecodedHand"]
