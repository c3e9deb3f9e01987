"""What every command shares: error handling, warnings on stderr, option parsing, JSON output."""

from __future__ import annotations

import errno
import functools
import json
import os
import sys
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import typer


@dataclass
class _State:
    debug: bool = os.environ.get("REGIONGRASP_DEBUG", "") not in ("", "0")


STATE = _State()


def err_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"warning: {message}", file=sys.stderr)


def guarded(func: Callable[..., Any]) -> Callable[..., Any]:
    """Run a command body; turn package errors into one line on stderr and their exit code."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from regiongrasp_cli.errors import RegionGraspError

        previous = warnings.showwarning
        warnings.showwarning = _show_warning
        try:
            result = func(*args, **kwargs)
            sys.stdout.flush()  # a full or closed stdout fails here, inside the handlers below
            return result
        except (typer.Exit, typer.Abort):
            raise
        except KeyboardInterrupt:  # (typer would turn it into a silent exit 130)
            print("error: interrupted (SIGINT); nothing half-written was kept", file=sys.stderr)
            raise typer.Exit(130) from None
        except RegionGraspError as exc:
            if STATE.debug:
                raise
            print(f"error: {one_line(str(exc))}", file=sys.stderr)
            raise typer.Exit(exc.exit_code) from None
        except OSError as exc:
            if STATE.debug or exc.errno not in _OUTPUT_ERRNOS:
                return _internal(exc)
            _silence_stdout()
            print(f"error: cannot write the output: {exc.strerror or exc}", file=sys.stderr)
            raise typer.Exit(2) from None
        except MemoryError:
            if STATE.debug:
                raise
            print("error: out of memory", file=sys.stderr)
            raise typer.Exit(1) from None
        except Exception as exc:  # an unexpected failure: still one line, traceback on --debug
            return _internal(exc)
        finally:
            warnings.showwarning = previous

    return wrapper


def _internal(exc: Exception):
    if STATE.debug:
        raise exc
    print(f"error: internal error: {type(exc).__name__}: {one_line(str(exc))} (rerun with --debug)", file=sys.stderr)
    raise typer.Exit(1) from None


_OUTPUT_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EPIPE, errno.EIO, errno.EFBIG}  # the output's device, not us


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's own flush at exit, on a full or
    closed stdout, neither fails again nor prints a traceback."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError):
        pass


class Terminated(BaseException):
    """SIGTERM or SIGHUP, raised in the main thread so that every `finally` (the temporary
    folders of atomic writes) runs before the process exits with 128 + signum."""

    def __init__(self, signum: int) -> None:
        import signal

        super().__init__(signum)
        self.signum, self.name = signum, signal.Signals(signum).name


def catch_termination() -> None:
    """Turn SIGTERM and SIGHUP into `Terminated` (a command may install its own handler, as
    training does to checkpoint first)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return

    def raise_terminated(signum, frame):
        raise Terminated(signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, raise_terminated)


def one_line(message: str, limit: int = 400) -> str:
    """A message as one line: whitespace runs (newlines, tabs) collapsed, long ones cut."""
    text = " ".join(message.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _json_safe(data: Any) -> Any:
    """`data` with NaN and infinities as null: JSON has no such numbers."""
    import math

    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _json_safe(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_json_safe(v) for v in data]
    return data


def print_json(data: Any) -> None:
    """Write a result to stdout as JSON (the machine-readable channel)."""
    sys.stdout.write(json.dumps(_json_safe(data), indent=2, sort_keys=False, allow_nan=False) + "\n")
    sys.stdout.flush()


def parse_vector(text: str, name: str, size: int = 3) -> tuple[float, ...]:
    """Parse 'x,y,z' into floats; raise InputError naming the option on anything else."""
    import math

    from regiongrasp_cli.errors import InputError

    parts = [p.strip() for p in text.replace(" ", ",").split(",") if p.strip()]
    if len(parts) != size:
        raise InputError(f"{name} needs {size} comma-separated numbers, got {len(parts)}: {text!r}")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise InputError(f"{name} must be numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{name} must be finite numbers, got {text!r}")
    return values


def require_positive(value: int | float | None, name: str) -> None:
    from regiongrasp_cli.errors import InputError

    if value is not None and value <= 0:
        raise InputError(f"{name} must be positive, got {value}")


def set_torch_threads(threads: int | None) -> None:
    """--threads N: torch's intra-op threads (None leaves torch's default)."""
    if threads is None:
        return
    from regiongrasp_cli.limits import check_threads

    check_threads(threads)
    import torch

    torch.set_num_threads(threads)


def config_overrides(section: str, overrides: list[str] | None, seed: int | None, max_steps: int | None) -> list[str]:
    """The --set list plus --seed / --max-steps as `<section>.seed=N` / `<section>.max_steps=N`."""
    sets = list(overrides or [])
    if seed is not None:
        sets.append(f"{section}.seed={seed}")
    if max_steps is not None:
        sets.append(f"{section}.max_steps={max_steps}")
    return sets


def exit_if_stopped(run_dir: Any, step: int, signum: int) -> None:
    """A training run stopped by SIGINT / SIGTERM (its checkpoint already written): one line
    on stderr and exit 128 + the signal's number (130 / 143), as a shell reports it."""
    if not signum:
        return
    import signal

    print(f"{run_dir}: stopped by {signal.Signals(signum).name} at step {step}, checkpoint written; "
          "continue with --resume", file=sys.stderr)
    raise typer.Exit(128 + signum)
