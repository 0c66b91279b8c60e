"""The seed's input format (Appendix A, "Input.txt") and its extension to every command.

One command a line: a keyword pair, then numbers separated by blanks (tabs and commas too).
The seed's three commands read exactly as the seed defines them:

=============================  ==================================================================
``HOME AXIS a1 .. a6``         define the home position and move there (PTP at 25 %)
``TRAP AXIS a1 .. a6 v``       PTP (trapezoidal profile) to the axes at v % speed
``CYCLOID AXIS a1 .. a6 t n``  the cycloid of eq. 4.5-4.6 in t s as n C_PTP steps (8 numbers)
=============================  ==================================================================

and the extension, in the same spirit (axes deg, positions mm, A B C deg, S and T as whole
numbers or as 'B010'):

=====================================  ==========================================================
``HOME AXIS a1 .. a6 v``               the same at v % speed
``GO HOME [v]``                        PTP back to the home position
``TRAP AXIS a1 .. a6 v C_PTP``         approximated: blend into the next PTP without stopping
``TRAP POS x y z a b c s t v [C_PTP]`` PTP to a pose with status S and turn T
``LIN POS x y z a b c s t v [C_DIS]``  straight line at v m/s
``CIRC POS xa .. ca x .. c s t v [C_DIS]``  circle through an auxiliary pose (6 numbers) to a pose
``CYCLOID POINTS a1 .. a6 t n``        the cycloid as precomputed points (``CYCLOID LOOP``: the
                                       runtime FOR loop; ``CYCLOID AXIS``: the program's default)
``WAIT SEC t``                         wait t s
``ACC AXIS p``                         acceleration of the PTP moves that follow, % of maximum
``APPROX CPTP p`` / ``APPROX CDIS mm`` approximation of the moves that follow
``TOOL n`` / ``BASE n``                select the robot's tool n (TOOL_DATA[n] of $config.dat, 0
                                       the flange) / base n (BASE_DATA[n], 0 the world)
``TOOL FRAME x y z a b c``             the frame of the tool selected (tool 1 when none is): what
                                       the simulation and the checks use; ``BASE FRAME``: the same
                                       for the base. The program selects the number, it does not
                                       write the frame (NAME_config.dat lists it to teach)
``RSI SETUP ip port``, ``RSI ON``, ``RSI OFF``   the seed's RSI monitor
=====================================  ==========================================================

Keywords in any case; blank lines are skipped; ``;``, ``#`` or ``//`` starts a comment; lines
may end in CRLF, LF or CR alone. A command's numbers may continue on the lines that follow it when those
lines hold only numbers (the layout of the seed's printed Input.txt, one number a line).

Every mistake raises :class:`~kr5lib.krl.program.ProgramError` as ``FILE:LINE: what is wrong``.

>>> p = parse_input("HOME AXIS 0 -90 90 0 0 0\\ntrap axis 10 -90 90 0 0 0 50\\n")
>>> [type(c).__name__ for c in p.commands]
['Home', 'PtpAxes']
>>> parse_input("TRAP AXIS 0 -90 90 0 0 0\\n", file="Input.txt")
Traceback (most recent call last):
...
kr5lib.krl.program.ProgramError: Input.txt:1: TRAP AXIS needs 7 numbers (6 axes and the speed %), got 6
"""
from __future__ import annotations

import math
import re

from .program import Program, ProgramError, Where

__all__ = ["parse_input", "read_input", "COMMANDS"]

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z")
_BITS = re.compile(r"'?B([01]+)'?\Z", re.IGNORECASE)
_COMMENT = re.compile(r";|#|//")
_MAX_ABS = 1e7

# keyword pair -> (counts allowed, description of the numbers, approximation suffix or None)
COMMANDS = {
    ("HOME", "AXIS"): ((6, 7), "6 axes, optionally the speed %", None),
    ("GO", "HOME"): ((0, 1), "nothing, optionally the speed %", None),
    ("TRAP", "AXIS"): ((7,), "6 axes and the speed %", "C_PTP"),
    ("PTP", "AXIS"): ((7,), "6 axes and the speed %", "C_PTP"),
    ("TRAP", "POS"): ((9,), "X Y Z A B C, S, T and the speed %", "C_PTP"),
    ("PTP", "POS"): ((9,), "X Y Z A B C, S, T and the speed %", "C_PTP"),
    ("LIN", "POS"): ((9,), "X Y Z A B C, S, T and the speed in m/s", "C_DIS"),
    ("CIRC", "POS"): ((15,), "the auxiliary X Y Z A B C, the end X Y Z A B C, S, T and the speed in m/s",
                      "C_DIS"),
    ("CYCLOID", "AXIS"): ((8,), "6 axes, the time in s and the number of steps", None),
    ("CYCLOID", "LOOP"): ((8,), "6 axes, the time in s and the number of steps", None),
    ("CYCLOID", "POINTS"): ((8,), "6 axes, the time in s and the number of steps", None),
    ("WAIT", "SEC"): ((1,), "the time in s", None),
    ("ACC", "AXIS"): ((1,), "the acceleration %", None),
    ("APPROX", "CPTP"): ((1,), "the approximation % ($APO.CPTP)", None),
    ("APPROX", "CDIS"): ((1,), "the approximation distance in mm ($APO.CDIS)", None),
    ("TOOL", "FRAME"): ((6,), "X Y Z A B C", None),
    ("BASE", "FRAME"): ((6,), "X Y Z A B C", None),
    ("TOOL", "N"): ((1,), "the tool number 0..16", None),
    ("BASE", "N"): ((1,), "the base number 0..32", None),
    ("RSI", "SETUP"): ((2,), "the IP address and the port", None),
    ("RSI", "ON"): ((0,), "nothing", None),
    ("RSI", "OFF"): ((0,), "nothing", None),
}
_KNOWN = ", ".join(" ".join(k) for k in COMMANDS)


def _strip(line: str) -> str:
    m = _COMMENT.search(line)
    return (line[:m.start()] if m else line).strip()


def _tokens(text: str):
    return [t for t in re.split(r"[\s,]+", text) if t]


def _number(tok: str, what: str, where: Where) -> float:
    low = tok.lower().lstrip("+-")
    if low in ("nan", "inf", "infinity"):
        raise ProgramError(f"{what} is {tok}: it must be a finite number", where)
    if not _NUMBER.match(tok):
        raise ProgramError(f"{what}: {tok!r} is not a number", where)
    value = float(tok)
    if not math.isfinite(value) or abs(value) > _MAX_ABS:
        raise ProgramError(f"{what} is {tok}: too large for the controller", where)
    return value + 0.0


_EMPTY_FIELD = re.compile(r",\s*,|,\s*\Z|\A\s*,")


def _no_empty_field(text: str, where: Where):
    m = _EMPTY_FIELD.search(text)
    if m:
        raise ProgramError(f"an empty field at column {m.start() + 1}: {text.strip()!r} has two separators with "
                           "no number between them (a number left out?)", where)


def _is_number_line(toks) -> bool:
    return bool(toks) and all(_NUMBER.match(t) or t.lower().lstrip("+-") in ("nan", "inf", "infinity")
                              for t in toks)


def _whole(value: float, what: str, where: Where) -> int:
    if value != int(value):
        raise ProgramError(f"{what} {value:g} is not a whole number", where)
    return int(value)


def _bits_or_whole(tok: str, what: str, where: Where) -> int:
    m = _BITS.match(tok)
    if m:
        return int(m.group(1), 2)
    return _whole(_number(tok, what, where), what, where)


def parse_input(text: str, file: str = "Input.txt", name: str = "KUKASRC", cycloid_form: str = "loop") -> Program:
    """Read the text of an input file into a :class:`Program` (checks the form, not the robot).

    Use :meth:`Program.resolve` (or :func:`read_input`) for the robot's checks.
    """
    if text.startswith("\ufeff"):
        text = text[1:]
    program = Program(name, cycloid_form=cycloid_form, source=file)
    lines = re.split(r"\r\n|\r|\n", text)        # CRLF (the controller's), LF and CR alone
    k = 0
    while k < len(lines):
        where = Where(file, k + 1)
        body = _strip(lines[k])
        k += 1
        if not body:
            continue
        _no_empty_field(body, where)
        toks = _tokens(body)
        if not toks:
            raise ProgramError(f"{body!r} holds separators only, no command", where)
        if _is_number_line(toks):
            raise ProgramError(f"numbers without a command: {body!r}", where)
        if len(toks) < 2:
            raise ProgramError(f"{toks[0]!r} is not a command: a command is a keyword pair such as "
                               f"TRAP AXIS (known: {_KNOWN})", where)
        key = (toks[0].upper(), toks[1].upper())
        if key[0] in ("TOOL", "BASE") and _NUMBER.match(toks[1]):
            key = (key[0], "N")             # TOOL n / BASE n: the controller's tool or base number
            toks = toks[:1] + ["N"] + toks[1:]
        if key not in COMMANDS:
            raise ProgramError(f"unknown command {' '.join(toks[:2])!r} (known: {_KNOWN})", where)
        args = toks[2:]
        last = k - 1
        # the seed's layout: numbers continue on the lines below, one or more a line
        while k < len(lines):
            nxt = _strip(lines[k])
            if not nxt:
                k += 1
                continue
            nt = _tokens(nxt)
            if not _is_number_line(nt):
                break
            _no_empty_field(nxt, Where(file, k + 1))
            args += nt
            last = k
            k += 1
        # blank lines skipped after the last number belong to nobody: step back to them
        k = last + 1
        _one(program, key, args, where, last + 1)
    return program


def _one(program: Program, key, args, where: Where, last_line: int):
    counts, what, suffix_word = COMMANDS[key]
    label = " ".join(key)
    approx = False
    if args and suffix_word and args[-1].upper() in ("C_PTP", "C_DIS"):
        if args[-1].upper() != suffix_word:
            raise ProgramError(f"{label} is approximated with {suffix_word}, not {args[-1].upper()}", where)
        approx = True
        args = args[:-1]
    if key == ("RSI", "SETUP"):
        if len(args) != 2:
            raise ProgramError(f"RSI SETUP needs 2 values ({what}), got {len(args)}", where)
        port = _whole(_number(args[1], "RSI port", where), "RSI port", where)
        program.rsi_setup(args[0], port, where=where)
        return
    for t in args:
        if not (_NUMBER.match(t) or _BITS.match(t)):
            if t.lower().lstrip("+-") in ("nan", "inf", "infinity"):
                raise ProgramError(f"{label}: {t} is not a finite number", where)
            raise ProgramError(f"{label}: {t!r} is not a number", where)
    if len(args) not in counts:
        need = " or ".join(str(c) for c in counts)
        lines = f" (lines {where.line}-{last_line})" if last_line > where.line else ""
        raise ProgramError(f"{label} needs {need} numbers ({what}), got {len(args)}{lines}", where)
    if key[0] in ("TRAP", "PTP", "LIN", "CIRC") and key[1] == "POS":
        # X Y Z A B C (twice for CIRC), then S and T (numbers or 'B010'), then the speed
        nums = [_number(tok, label, where) for tok in args[:-3]]
        s = _bits_or_whole(args[-3], f"{label} status S", where)
        t = _bits_or_whole(args[-2], f"{label} turn T", where)
        v = _number(args[-1], f"{label} speed", where)
        if key[0] == "CIRC":
            program.circ(nums[0:6], nums[6:12], s, t, v, approx, where=where)
        elif key[0] == "LIN":
            program.lin(nums[0:6], s, t, v, approx, where=where)
        else:
            program.ptp_pose(nums[0:6], s, t, v, approx, where=where)
        return
    if any(_BITS.match(t) and not _NUMBER.match(t) for t in args):
        bad = next(t for t in args if not _NUMBER.match(t))
        raise ProgramError(f"{label}: {bad!r} is not a number", where)
    nums = [_number(t, label, where) for t in args]
    if key == ("HOME", "AXIS"):
        program.home(nums[:6], *(nums[6:7] or [25.0]), where=where)
    elif key == ("GO", "HOME"):
        program.go_home(*(nums or [25.0]), where=where)
    elif key[0] in ("TRAP", "PTP"):
        program.ptp(nums[:6], nums[6], approx, where=where)
    elif key[0] == "CYCLOID":
        form = {"AXIS": None, "LOOP": "loop", "POINTS": "points"}[key[1]]
        steps = nums[7]
        if steps != int(steps):
            raise ProgramError(f"step count {steps:g} is not a whole number", where)
        program.cycloid(nums[:6], nums[6], int(steps), form, where=where)
    elif key == ("WAIT", "SEC"):
        program.wait(nums[0], where=where)
    elif key == ("ACC", "AXIS"):
        program.acc(nums[0], where=where)
    elif key == ("APPROX", "CPTP"):
        program.approximation(cptp_pct=nums[0], where=where)
    elif key == ("APPROX", "CDIS"):
        program.approximation(cdis_mm=nums[0], where=where)
    elif key == ("TOOL", "FRAME"):
        program.tool(nums, where=where)
    elif key == ("BASE", "FRAME"):
        program.base(nums, where=where)
    elif key == ("TOOL", "N"):
        program.tool(number=nums[0], where=where)
    elif key == ("BASE", "N"):
        program.base(number=nums[0], where=where)
    elif key == ("RSI", "ON"):
        program.rsi_on(where=where)
    elif key == ("RSI", "OFF"):
        program.rsi_off(where=where)


def read_input(path, name: str = "KUKASRC", cycloid_form: str = "loop", controller="krc2", profile=None) -> Program:
    """Read and check an input file: a :class:`Program` that :meth:`~Program.resolve` accepts.

    Any problem raises ProgramError ``FILE:LINE: what is wrong`` (line 1 for a file that cannot
    be read as text).
    """
    import os
    from .parse import read_program_file
    shown = os.fspath(path)
    text = read_program_file(shown, shown)
    program = parse_input(text, file=shown, name=name, cycloid_form=cycloid_form)
    program.resolve(controller=controller, profile=profile)
    return program
