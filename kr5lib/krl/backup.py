"""The controller's own data from a backup: ``--backup DIR`` reads a :class:`kr5lib.motion.Profile`.

A KR C2 (KSS 5.x) or KR C4 (KSS 8.x) backup holds ``R1/System/$config.dat`` (DEF_ACC_PTP,
DEF_VEL_ORI1 ..., PDEFAULT, LDEFAULT, XHOME, TOOL_DATA[n], BASE_DATA[n], LOAD_DATA[n]),
``R1/Mada/$machine.dat`` ($APO_DIS_PTP[1..6]), ``STEU/Mada/$custom.dat`` ($CP_VEL_TYPE) and
``R1/Mada/$robcor.dat`` ($ADAP_ACC). :func:`read_backup` finds each file anywhere under DIR (by
name, in any case) and takes the values it knows from it; a value the backup does not hold keeps
the controller's default (docs/kr5-arc.md, "The controller profile"), and the profile's
``source`` says which files were read. A value that cannot be read is a ProgramError
``FILE:LINE``. :func:`read_config_lines` reads the same assignments from any text, e.g. the
``NAME_config.dat`` that generate writes beside a program.

>>> d = read_config_lines("INT DEF_ACC_PTP=40\\nTOOL_DATA[2]={X 1.0,Y 0.0,Z 2.5,A 0.0,B 0.0,C 0.0}\\n", "c.dat")
>>> d["DEF_ACC_PTP"], d["TOOL_DATA"][2]
(40.0, (1.0, 0.0, 2.5, 0.0, 0.0, 0.0))
"""
from __future__ import annotations

import os
import re

from .program import ProgramError, Where

__all__ = ["read_backup", "read_config_lines", "BACKUP_FILES"]

BACKUP_FILES = ("$config.dat", "$machine.dat", "$custom.dat", "$robcor.dat")

_LINE = re.compile(r"^\s*(?:DECL\s+)?(?:[A-Z_][A-Z0-9_]*\s+)?(\$?[A-Z_][A-Z0-9_]*)\s*(?:\[\s*(\d+)\s*\])?\s*=\s*(.+?)\s*$",
                   re.IGNORECASE)
_NUM = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z")
_SCALARS = {"DEF_ACC_PTP", "DEF_VEL_CP", "DEF_ACC_CP", "DEF_VEL_ORI1", "DEF_ACC_ORI1", "DEF_APO_CPTP",
            "DEF_APO_CDIS", "DEF_APO_CORI", "DEF_APO_CVEL", "$APO_DIS_PTP"}
_ENUMS = {"$CP_VEL_TYPE", "$ADAP_ACC"}
_FRAMES = {"TOOL_DATA", "BASE_DATA"}
_FRAME = ("X", "Y", "Z", "A", "B", "C")


def _strip(line):
    # a ';' starts a comment outside strings
    out, q = [], False
    for ch in line:
        if ch == '"':
            q = not q
        if ch == ";" and not q:
            break
        out.append(ch)
    return "".join(out)


def _components(text, names, where, what):
    body = text.strip()
    if not (body.startswith("{") and body.endswith("}")):
        raise ProgramError(f"{what} = {text!r} is not a structure {{...}}", where)
    vals = {}
    for m in re.finditer(r"([A-Z][A-Z0-9_]*)\s+([^,{}]+)", body[1:-1], re.IGNORECASE):
        vals[m.group(1).upper()] = m.group(2).strip()
    out = []
    for n in names:
        v = vals.get(n, "0.0")
        if not _NUM.match(v):
            raise ProgramError(f"{what}.{n} = {v!r} is not a number", where)
        out.append(float(v))
    return tuple(out)


def read_config_lines(text, file):
    """The controller data an assignment text holds: {name: value}; tables as {n: value}.

    Known names: DEF_* of $config.dat, $APO_DIS_PTP, $CP_VEL_TYPE, $ADAP_ACC, PDEFAULT, LDEFAULT
    (VEL, ACC, APO_DIST and APO_MODE), XHOME, TOOL_DATA[n], BASE_DATA[n], LOAD_DATA[n] (as text);
    other lines are skipped.
    """
    out = {}
    for k, raw in enumerate(re.split(r"\r\n|\r|\n", text), 1):
        line = _strip(raw)
        m = _LINE.match(line)
        if not m:
            continue
        name, idx, value = m.group(1).upper(), m.group(2), m.group(3)
        where = Where(file, k)
        label = f"{name}[{idx}]" if idx else name
        if name in _SCALARS:
            if not _NUM.match(value):
                raise ProgramError(f"{label} = {value!r} is not a number", where)
            if idx is None:
                out[name] = float(value)
            else:
                out.setdefault(name, {})[int(idx)] = float(value)
        elif name in _ENUMS:
            if not re.fullmatch(r"#[A-Z_0-9]+", value, re.IGNORECASE):
                raise ProgramError(f"{label} = {value!r} is not a value like #CONSTANT", where)
            out[name] = value.upper()
        elif name in _FRAMES and idx is not None:
            out.setdefault(name, {})[int(idx)] = _components(value, _FRAME, where, label)
        elif name == "LOAD_DATA" and idx is not None:
            out.setdefault(name, {})[int(idx)] = value.strip()
        elif name == "XHOME":
            out[name] = _components(value, ("A1", "A2", "A3", "A4", "A5", "A6"), where, label)
        elif name in ("PDEFAULT", "LDEFAULT"):
            out[name] = _components(value, ("VEL", "ACC", "APO_DIST"), where, label)
            mode = re.search(r"APO_MODE\s+(#\w+)", value, re.IGNORECASE)
            if mode:
                out[name + ".APO_MODE"] = mode.group(1).upper()
    return out


def _find(folder):
    found = {}
    for root, dirs, files in sorted(os.walk(folder)):
        dirs.sort()
        for f in sorted(files):
            key = f.lower()
            if key in BACKUP_FILES and key not in found:
                found[key] = os.path.join(root, f)
    return found


def _read_text(path):
    from .parse import read_program_file
    return read_program_file(path, os.path.basename(path))


def read_backup(folder, controller="krc2"):
    """The :class:`kr5lib.motion.Profile` of a controller backup in ``folder`` (see the module)."""
    from kr5lib import motion
    folder = os.fspath(folder)
    if not os.path.isdir(folder):
        raise ProgramError("no such folder (--backup DIR: the controller's backup)", Where(folder, 0))
    files = _find(folder)
    if not files:
        raise ProgramError(f"no {', '.join(BACKUP_FILES)} in this folder (--backup DIR)", Where(folder, 0))
    data = {}
    for key in BACKUP_FILES:
        if key in files:
            data.update(read_config_lines(_read_text(files[key]), files[key]))
    base = motion.profile_of(controller)
    kw = {}
    pick = {"DEF_ACC_PTP": "def_acc_ptp", "DEF_VEL_CP": "vel_cp", "DEF_ACC_CP": "acc_cp", "DEF_VEL_ORI1": "vel_ori",
            "DEF_ACC_ORI1": "acc_ori", "$CP_VEL_TYPE": "cp_vel_type", "$ADAP_ACC": "adap_acc"}
    for name, attr in pick.items():
        if name in data:
            kw[attr] = data[name]
    apo = list(base.apo)
    for i, name in enumerate(("DEF_APO_CPTP", "DEF_APO_CDIS", "DEF_APO_CORI", "DEF_APO_CVEL")):
        if name in data:
            apo[i] = data[name]
    kw["apo"] = tuple(apo)
    if "$APO_DIS_PTP" in data:
        d = data["$APO_DIS_PTP"]
        kw["apo_dis_ptp"] = tuple(d.get(i, base.apo_dis_ptp[i - 1]) for i in range(1, 7))
    for name, attr in (("PDEFAULT", "pdefault"), ("LDEFAULT", "ldefault")):
        if name in data:
            kw[attr] = data[name]
    if "PDEFAULT.APO_MODE" in data:
        kw["apo_mode"] = data["PDEFAULT.APO_MODE"]
    for name, attr in (("TOOL_DATA", "tool_data"), ("BASE_DATA", "base_data"), ("LOAD_DATA", "load_data"),
                       ("XHOME", "xhome")):
        if name in data:
            kw[attr] = data[name]
    read = ", ".join(sorted(os.path.basename(p) for p in files.values()))
    kw["source"] = f"backup {folder} ({read}; any value not in it: {base.source})"
    return base.replace(**kw)
