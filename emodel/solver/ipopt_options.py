"""IPOPT options as every backend sets them: a bad one is refused in one line that names it and says why.

IPOPT says why it refuses an option only on its own standard output (its
journalist), before any ``print_level`` applies, and each front end then says
less: the C interface returns false, cyipopt raises a bare ``TypeError('Error
while assigning an option')``, CasADi's nlpsol a ``RuntimeError`` from deep in
its C++ ("Invalid options were detected by Ipopt").  So the options are set
with the process's file descriptor 1 captured (:func:`captured_stdout`), and a
refusal becomes an :class:`OptionError` whose message is IPOPT's own reason
condensed to one line (:func:`reason`): the option, the value, what is wrong
and what IPOPT takes (its type and range, or its valid settings).

IPOPT also reads ``ipopt.opt`` from the working folder unless told otherwise,
which would let a file nobody named change every solve (and an invalid line in
it came back as "failed (Invalid Option)", unnamed).  emodel passes its
options itself: ``option_file_name`` is '' unless the caller names a file, and
a named file's lines are checked as options are (:func:`file_options`), each
refusal naming the file and the line.
"""
from __future__ import annotations

import contextlib
import ctypes
import io
import os
import re
import sys
import tempfile

import numpy as np

OPTION_FILE = "option_file_name"


class OptionError(ValueError):
    """An IPOPT option that IPOPT (or its front end) refuses: one line naming it and the reason."""


class OptionTypeError(OptionError, TypeError):
    """An option value that is not a str, int or float (what IPOPT's option types can hold)."""


def check_type(key, value):
    """Refuse a value IPOPT's options cannot hold (a bool or a list is neither IPOPT's int nor its number)."""
    if isinstance(value, bool) or not isinstance(value, (str, int, float, np.integer, np.floating)):
        raise OptionTypeError(f"IPOPT option {key!r}: value {value!r} must be a str, int or float")


@contextlib.contextmanager
def captured_stdout():
    """What is written to standard output inside the block, in the yielded list (one str, after the
    block): by C code to file descriptor 1 (libipopt, cyipopt's Ipopt) and through ``sys.stdout``
    (CasADi sends its plugins' output there); Python's and C's buffers are flushed at both ends so
    that nothing crosses over."""
    libc = ctypes.CDLL(None)
    out = []
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    python = io.StringIO()
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        try:
            with contextlib.redirect_stdout(python):
                yield out
        finally:
            libc.fflush(None)
            os.dup2(saved, 1)
            os.close(saved)
            sink.seek(0)
            out.append(sink.read().decode(errors="replace") + python.getvalue())


_RANGE = re.compile(r"^\s*(-inf|\S+)\s*(<=?)\s*\((.*)\)\s*(<=?)\s*(\+inf|\S+)\s*$")
_HEADING = re.compile(r"^###\s*(\S+)\s*\((.*)\)\s*###\s*$")


def reason(text) -> str:
    """IPOPT's refusal of an option (what it printed) condensed to one line: what is wrong, then what the
    option takes, from the documentation block IPOPT prints after it (its type and range, or its
    valid settings, and its default)."""
    lines = [line.rstrip() for line in text.splitlines() if line.strip()]
    if not lines:
        return "IPOPT gave no reason"
    first = re.sub(r"\s+", " ", lines[0].strip())
    for pattern, said in ((r"It is not a valid option", "no such option"),
                          (r"is not a valid setting for Option", "not a valid setting"),
                          (r"but it is of type \w+, not of type (\w+)", r"wrong type (a \1)")):
        found = re.search(pattern, first)
        if found:
            first = found.expand(said)
            break
    name = kind = bounds = default = None
    settings, in_settings = [], False
    for line in lines[1:]:
        heading = _HEADING.match(line.strip())
        if heading:
            name, kind = heading.group(1), heading.group(2).lower()
            continue
        found = _RANGE.match(line)
        if found and name is not None:
            lo, op_lo, default, op_hi, hi = found.groups()
            bounds = f"{lo} {op_lo} {name} {op_hi} {hi}"
            continue
        if line.strip() == "Valid Settings:":
            in_settings = True
            continue
        if in_settings and line.startswith(("\t", " ")):
            settings.append(line.strip().split(" ", 1)[0])
            continue
        in_settings = False
        found = re.match(r'^Default:\s*"(.*)"', line.strip())
        if found:
            default = found.group(1)
    if name is None:
        return first
    if settings:
        takes = f"{name} is one of {', '.join(settings)}"
    else:
        takes = f"{name} is {'an' if kind[0] in 'aeiou' else 'a'} {kind}" + (f", {bounds}" if bounds else "")
    return f"{first}: {takes}" + (f" (default {default})" if default is not None else "")


def refused(key, value, text) -> OptionError:
    """The OptionError for ``key = value`` that IPOPT refused, printing ``text``."""
    return OptionError(f"IPOPT rejected option {key}={value!r}: {reason(text)}")


def set_all(add, options):
    """Set every option through ``add(key, value)`` (a front end's own call, which returns False or raises
    on a refusal) with IPOPT's output captured; the first refusal is an :class:`OptionError` with
    IPOPT's reason.  A named option file's lines are checked the same way first."""
    for key, value in options.items():
        check_type(key, value)
    for key, word, where in file_options(options):
        _set_file_line(add, key, word, where)
    for key, value in options.items():
        _set_one(add, key, value, None)


def _set_one(add, key, value, where):
    with captured_stdout() as printed:
        try:
            ok = add(key, value) is not False
        except (TypeError, ValueError):   # cyipopt's bare TypeError
            ok = False
    if not ok:
        error = refused(key, value, printed[0])
        raise OptionError(f"{where}: {error}") if where else error


def _set_file_line(add, key, word, where):
    """A line of an option file: IPOPT reads its value by the option's type, so each reading of the word
    (an integer, a number, a string, as it parses) is tried; a refusal that is not about the type is
    the one reported."""
    errors = []
    for value in readings(word):
        try:
            _set_one(add, key, value, where)
            return value
        except OptionError as exc:
            errors.append(exc)
    # reason() rewords the type errors; when every reading is of the wrong type, the word as it most plainly parses
    raise next((e for e in errors if ": wrong type (" not in str(e)), errors[0])


def read_words(add, words) -> dict:
    """Each option's value word (``{key: 'word'}``, as a command line gives it) read by the option's type,
    as a line of an option file is (:func:`_set_file_line`): {key: the value IPOPT accepted}, or the first
    refusal as an :class:`OptionError`."""
    return {key: _set_file_line(add, key, word, None) for key, word in words.items()}


def with_file_default(options) -> dict:
    """``options`` with ``option_file_name`` '' unless the caller named a file (see the module docstring);
    an ``ipopt.opt`` in the working folder, which IPOPT would have read, is named once on stderr."""
    global _IGNORED_SHOWN
    out = dict(options)
    if OPTION_FILE not in out:
        out[OPTION_FILE] = ""
        if not _IGNORED_SHOWN and os.path.isfile(IPOPT_DEFAULT_FILE):
            _IGNORED_SHOWN = True
            print(f"emodel: notice: {os.path.abspath(IPOPT_DEFAULT_FILE)} is not read (emodel passes IPOPT its "
                  f"options itself); to use it, give options={{'{OPTION_FILE}': '{IPOPT_DEFAULT_FILE}'}}",
                  file=sys.stderr, flush=True)
    return out


IPOPT_DEFAULT_FILE = "ipopt.opt"   # what IPOPT reads from the working folder when option_file_name is not set
_IGNORED_SHOWN = False


def file_options(options):
    """[(key, value word, 'IPOPT option file F, line N')] of the option file ``options`` names (none if it
    names none): IPOPT's format, a keyword and a value per line, ``#`` starting a comment."""
    name = options.get(OPTION_FILE) or ""
    if not name:
        return []
    try:
        with open(name) as handle:
            text = handle.read()
    except OSError as exc:
        raise OptionError(f"IPOPT option file {name}: cannot read it ({exc.strerror or exc})") from None
    out = []
    for number, line in enumerate(text.splitlines(), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        where = f"IPOPT option file {name}, line {number}"
        if len(words) != 2:
            raise OptionError(f"{where}: expected a keyword and a value, got {line.strip()!r}")
        out.append((words[0], words[1], where))
    return out


def readings(word):
    """The values a word of an option file can be, in the order IPOPT's types are tried: an int, a
    float, the word itself."""
    out = []
    for kind in (int, float):
        try:
            out.append(kind(word))
        except ValueError:
            pass
    return out + [word]
