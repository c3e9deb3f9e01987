"""The package's exceptions and warnings: the CLI turns them into one line and an exit code."""


class RegionGraspError(Exception):
    """Base of every expected failure. `exit_code` is what the CLI exits with."""

    exit_code = 1


class InputError(RegionGraspError):
    """Bad input from the user: a file, an option value, an output path."""

    exit_code = 2


class RegionGraspWarning(UserWarning):
    """Something suspicious that does not stop the run (units, a centre off the surface)."""
