import numpy as np
import pytest

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.objects.families import FAMILIES, family_names, get_family, make_object

SEEDS = range(0, 240, 20)  # 12 seeds per family, spread out
REQUIRED = {"bottle", "bowl", "can", "jar", "knife", "cellphone", "camera", "remote",  # ObMan's eight
            "mug", "box", "ball", "cylinder", "cup"}


def test_registry_has_the_required_families_and_irregular_ones():
    names = set(family_names())
    assert REQUIRED <= names
    assert {"blob", "stone", "toy"} <= names


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_family_gives_closed_solids_in_its_size_range(name):
    fam = FAMILIES[name]
    lo, hi = fam.size_range
    for seed in SEEDS:
        mesh = fam.make(seed)
        what = f"{name}-{seed:04d}"
        assert mesh.is_watertight and mesh.is_winding_consistent, what
        assert mesh.volume > 0, what
        assert mesh.body_count == 1, what
        ext = np.sort(mesh.extents)
        assert lo <= ext[2] <= hi, (what, ext)
        assert ext[0] >= fam.min_thickness, (what, ext)
        # placed: resting on z = 0, centred in x/y, in metres (no side over 35 cm)
        assert mesh.bounds[0][2] == pytest.approx(0.0, abs=1e-6)
        assert np.allclose((mesh.bounds[0][:2] + mesh.bounds[1][:2]) / 2, 0.0, atol=1e-6)
        assert len(mesh.faces) < 20000, what


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_family_is_deterministic_and_varied(name):
    a, b = make_object(name, 7), make_object(name, 7)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    extents = np.array([np.sort(make_object(name, s).extents) for s in range(6)])
    # proportions differ between seeds, not one shape rescaled
    ratios = extents[:, :2] / extents[:, 2:3]
    assert np.ptp(ratios, axis=0).max() > 0.02 or name == "ball" and np.ptp(extents[:, 2]) > 0.01


def test_mug_has_a_handle_with_a_finger_hole():
    mug = make_object("mug", 0)
    # genus 1 handle loop + open cup: Euler characteristic of a closed genus-1 surface is 0
    assert mug.euler_number == 0
    ext = np.sort(mug.extents[:2])
    assert ext[1] - ext[0] > 0.01  # the handle sticks out on one side


def test_bad_family_and_seed_are_input_errors():
    with pytest.raises(InputError, match="unknown object family"):
        get_family("spoon")
    with pytest.raises(InputError, match="seed"):
        make_object("mug", -1)
