"""The command lines' shared conventions.

- Arguments are checked before any work. A bad one prints ONE line on stderr,
  ``<prog>: error: argument --name: <what is wrong, naming the value>``, no usage block and
  no traceback, and exits 2 (`ArgumentParser.error`, also used by argparse's own checks).
  An output that cannot be written where it is asked for (`check_output`) is a bad argument
  too: found before the work, not at its end.
- A run that fails or diverges exits 1 with the reason (`fail`).
- Help texts give every option's default (`HelpFormatter`) and, in the help string, its unit.
- Long loops show progress (`Progress`): a tqdm bar with an ETA on a terminal, plain lines
  every few seconds otherwise (logs, CI, pipes).
- The program is named as the user typed it: the scripts/* wrappers set DYNSTALL_PROG
  (e.g. "scripts/demo"); run directly it is the console script's name (dynstall-demo).
- The wrappers check the arguments before they build anything: with DYNSTALL_CHECK_ONLY=1 a
  tool parses and checks its arguments and exits (0 when they are good) at
  `ArgumentParser.arguments_checked()`, before the checks that need built files (the FMU).
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys
import time

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def prog_name(default: str) -> str:
    return os.environ.get("DYNSTALL_PROG") or default


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Every option's default in its help line; descriptions and epilogs kept as written."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (action.default is None or action.default is argparse.SUPPRESS or action.default is False) \
                and "%(default)" not in text:
            return text  # nothing worth saying ("default: None")
        return super()._get_help_string(action)


class ArgumentParser(argparse.ArgumentParser):
    """argparse with the one-line error of this package: ``<prog>: error: <message>``, exit 2."""

    def __init__(self, *args, prog: str | None = None, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, prog=prog_name(prog) if prog else None, **kwargs)

    def error(self, message: str):  # noqa: D401  (argparse's hook)
        message = " ".join(str(message).split())  # one line, whatever the message held
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_USAGE)

    def arguments_checked(self):
        """The end of the checks that need no built file: with DYNSTALL_CHECK_ONLY=1 (the
        wrappers' pass before they build) the program ends here, exit 0."""
        if os.environ.get("DYNSTALL_CHECK_ONLY") == "1":
            sys.exit(EXIT_OK)

    # -- checks on parsed values (call after parse_args, before any work)
    def bad(self, option: str, message: str):
        """Rejects one argument: ``<prog>: error: argument <option>: <message>``."""
        self.error(f"argument {option}: {message}")

    def check_positive(self, option: str, value, unit: str = "", allow_zero: bool = False):
        """value > 0 (>= 0 with allow_zero) and finite."""
        ok = value is not None and math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
        if not ok:
            self.bad(option, f"{value:g}{' ' + unit if unit else ''}: must be a finite number "
                             f"{'>= 0' if allow_zero else '> 0'}")

    def check_finite(self, option: str, value, unit: str = ""):
        if value is None or not math.isfinite(value):
            self.bad(option, f"{value}{' ' + unit if unit else ''}: must be a finite number")

    def check_at_least(self, option: str, value: int, least: int, why: str = ""):
        if value < least:
            self.bad(option, f"{value}: must be >= {least}{' (' + why + ')' if why else ''}")

    def check_below(self, option: str, value: float, bound: float, why: str = ""):
        if not value < bound:
            self.bad(option, f"{value:g}: must be < {bound:g}{' (' + why + ')' if why else ''}")

    def check_output(self, option: str, path, folder: bool = False):
        """An output the run will write — a file, or a folder with folder=True — can be written
        there: it is not of the other kind, and the nearest part of its path that exists is a
        writable folder (what is missing the run creates). Checked before any work, so a long
        run does not end on a path it cannot write. '' or None: no output, nothing checked."""
        if path is None or str(path) == "":
            return
        p = pathlib.Path(path)
        if p.exists():
            if folder and not p.is_dir():
                self.bad(option, f"{path}: exists and is not a folder")
            if not folder and p.is_dir():
                self.bad(option, f"{path}: is a folder, not a file")
        existing = p if folder else p.parent
        existing = pathlib.Path(os.path.abspath(existing))
        while not existing.exists():
            existing = existing.parent
        if not existing.is_dir():
            self.bad(option, f"{path}: cannot be created ({existing} is not a folder)")
        if not os.access(existing, os.W_OK | os.X_OK):
            self.bad(option, f"{path}: cannot be written ({existing} is not writable)")


def fail(prog: str, message: str) -> int:
    """Reports a run that failed or diverged (one line per line of `message`); returns 1."""
    for line in str(message).splitlines() or [""]:
        sys.stderr.write(f"{prog}: {line}\n")
    return EXIT_FAILED


class Progress:
    """Progress of a loop of known length: ``with Progress(total, "what", "unit") as p: p.update()``.

    On a terminal (stderr is a tty) a tqdm bar with rate and ETA; otherwise a plain line
    ``<what>: 40/120 unit (33 %), 12 s, ETA 24 s`` at most every `every_s` seconds and at the
    end. `enabled=False` shows nothing."""

    def __init__(self, total: int, what: str, unit: str = "it", every_s: float = 10.0,
                 enabled: bool = True, stream=None):
        self.total = max(int(total), 0)
        self.what = what
        self.unit = unit
        self.every_s = every_s
        self.stream = stream or sys.stderr
        self.done = 0
        self.started = time.monotonic()
        self._last = self.started
        self._bar = None
        self._enabled = enabled
        self._closed = False
        if enabled and _isatty(self.stream):
            from tqdm import tqdm

            # a terminal that reports no size (a pty nobody sized: `script`, some CI runners,
            # `docker exec -t`) gives tqdm 0 columns and -1 rows, and it draws nothing: 80 x 20 then
            sized = _sized(self.stream)
            self._bar = tqdm(total=self.total, desc=what, unit=unit, file=self.stream, leave=False,
                             dynamic_ncols=sized, ncols=None if sized else 80, nrows=None if sized else 20)

    @property
    def interactive(self) -> bool:
        """Whether a live bar is shown (a terminal)."""
        return self._bar is not None

    def update(self, n: int = 1):
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
            return
        if not self._enabled:
            return
        now = time.monotonic()
        if now - self._last >= self.every_s and self.done < self.total:
            self._last = now
            self._line(now)

    def note(self, text: str):
        """A short status beside the bar (tqdm postfix; ignored in plain mode)."""
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def _line(self, now: float):
        elapsed = now - self.started
        share = self.done / self.total if self.total else 1.0
        eta = elapsed * (1 - share) / share if share > 0 else float("nan")
        eta_text = f", ETA {eta:.0f} s" if self.done < self.total and math.isfinite(eta) else ""
        self.stream.write(f"{self.what}: {self.done}/{self.total} {self.unit} ({100 * share:.0f} %), "
                          f"{elapsed:.0f} s{eta_text}\n")
        self.stream.flush()

    def close(self):
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        elif self._enabled and self.done and time.monotonic() - self.started >= self.every_s:
            self._line(time.monotonic())  # long runs end with a last line; short ones stay quiet

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _sized(stream) -> bool:
    """Whether the terminal of `stream` reports a size (columns and lines)."""
    try:
        size = os.get_terminal_size(stream.fileno())
    except (OSError, ValueError, AttributeError):
        return False
    return size.columns > 0 and size.lines > 0


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except Exception:
        return False
