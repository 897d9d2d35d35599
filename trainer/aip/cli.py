"""How the command-line tools (train.py, export_onnx.py, ship.py, evaluate.py) end on a mistake.

A mistake in what the user gave (a config key or value, a checkpoint, a file) ends in one line
on stderr that names it, and exit status 2, without a traceback; `--debug` anywhere on the
command line shows the traceback instead. Anything else is a bug and keeps its traceback.

    if __name__ == "__main__":
        sys.exit(cli.run(main))
"""

from __future__ import annotations

import pickle
import sys
import traceback
from collections.abc import Callable
from pathlib import Path

from aip.config import ConfigError
from aip.runlog import CheckpointError

EXIT_USAGE = 2  # a mistake in the input (argparse uses 2 as well)
EXIT_INTERRUPTED = 130  # stopped by SIGINT (Ctrl-C), 128 + 2


class UserError(Exception):
    """A mistake in the input that the tool explains in one line (no traceback)."""


def _user_errors() -> tuple[type[BaseException], ...]:
    from aip.motion.clip import ClipError
    from aip.motion.dataset import ManifestError
    from aip.motion.skeleton import MotionImportError

    return (
        UserError,
        ConfigError,
        CheckpointError,
        ManifestError,
        MotionImportError,
        ClipError,
        FileNotFoundError,
        NotADirectoryError,
        IsADirectoryError,
        PermissionError,
    )


def _torch_load_failure(e: BaseException) -> str | None:
    """The one-line report of a damaged file met inside torch.load (a tool that calls torch.load
    itself rather than runlog.load_checkpoint), or None if the error came from elsewhere."""
    if not isinstance(e, (RuntimeError, EOFError, pickle.UnpicklingError, OSError)):
        return None
    for frame, _ in traceback.walk_tb(e.__traceback__):
        code = frame.f_code
        if code.co_name == "load" and Path(code.co_filename).name == "serialization.py":
            f = frame.f_locals.get("f")
            what = f"{f}: " if isinstance(f, (str, Path)) else ""
            reason = str(e).split(". ")[0] or type(e).__name__
            return f"{what}truncated or not a torch file ({reason})"
    return None


def one_line(e: BaseException) -> str:
    text = str(e).strip() or type(e).__name__
    if isinstance(e, OSError) and e.filename and str(e.filename) not in text:
        text = f"{e.filename}: {text}"
    return " ".join(text.split())


def run(main: Callable, argv: list[str] | None = None, errors: tuple[type[BaseException], ...] = ()) -> int:
    """main() (argv None: it reads sys.argv, from which `--debug` is taken out first) or
    main(argv); its return value is the exit status. `errors` adds the tool's own error types."""
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    args = [a for a in args if a != "--debug"]
    prog = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "aip"
    try:
        if argv is None:
            sys.argv[1:] = args
            status = main()
        else:
            status = main(args)
    except _user_errors() + tuple(errors) as e:
        if debug:
            raise
        print(f"{prog}: error: {one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:
        report = _torch_load_failure(e)
        if report is None or debug:
            raise
        print(f"{prog}: error: {report}", file=sys.stderr)
        return EXIT_USAGE
    return int(status or 0)
