import torch

from regiongrasp_cli.model.condition import ConditionRegionEncoder, masked_max


def test_an_empty_set_pools_to_zeros_and_keeps_z_c_finite():
    tokens = torch.randn(2, 8, 4)
    mask = torch.zeros(2, 8, dtype=torch.bool)
    mask[0, 3] = True
    pooled = masked_max(tokens, mask)
    torch.testing.assert_close(pooled[0], tokens[0, 3])
    assert torch.equal(pooled[1], torch.zeros(4))
    cre = ConditionRegionEncoder(4, (16,), 8)
    assert torch.isfinite(cre(tokens, torch.zeros(2, 8, dtype=torch.bool))).all()
