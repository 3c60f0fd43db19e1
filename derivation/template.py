"""The params file's documentation, written from its schema (derivation/schema.py):

- ``template(params)``: a complete, commented params file (``python -m derivation --template``): every
  key with its unit, default, rule, meaning and how to find its value. The keys the source file sets
  are active lines with its values; every other key is a commented-out line at its default, so the
  template loads to the same scenario as its source.
- ``keys_table()``: the Markdown table of every key (``python -m derivation --keys``; the README
  carries it between its ``params-keys`` markers).
"""
from __future__ import annotations

import textwrap
from pathlib import Path

from .params import Params, section_defaults, toml_literal, unit_text
from .schema import REQUIRED, REQUIRED_SECTIONS, SECTIONS, Derived, Key, NoDefault, keys_of

SHIPPED_EXAMPLE = Path(__file__).resolve().parent.parent / "params" / "festo-dmsp20-elbow.toml"
TABLE_BEGIN = "<!-- params-keys:begin (python -m derivation --keys) -->"
TABLE_END = "<!-- params-keys:end -->"
WIDTH = 110


def literal(value) -> str:
    """A value as TOML spells it, in full (floats by repr, so that they read back bit for bit)."""
    return toml_literal(value, limit=10**6)


def default_text(k: Key) -> str:
    d = k.default
    if d is REQUIRED:
        return "required"
    if isinstance(d, (Derived, NoDefault)):
        return d.text
    return literal(d)


def rule_text(k: Key, annotation: str) -> str:
    kind = {"float": "a number", "int": "an integer", "bool": "true or false", "str": "a string",
            "tuple[str, ...]": "a list of strings"}.get(annotation)
    if kind is None:
        kind = f"a list of {annotation.count('float')} numbers"
    return f"{kind}, {k.rule.doc}" if k.rule is not None else kind


def _unit(k: Key, length_unit: str) -> str:
    return "-" if k.unit == "-" else "dimensionless" if k.unit == "1" else unit_text(k.unit, length_unit)


def _comment(text: str, indent: str = "") -> list[str]:
    return textwrap.wrap(text, WIDTH, initial_indent="# " + indent, subsequent_indent="#   " + indent,
                         break_long_words=False, break_on_hyphens=False)


def _key_lines(fname: str, k: Key, annotation: str, value, given: bool, length_unit: str) -> list[str]:
    alt = k.alternative
    unit = "" if k.unit == "-" else f" ({_unit(k, length_unit)})"
    default = "required" if k.default is REQUIRED else f"default {default_text(k)}"
    lines = _comment(f"{fname}{unit}: {k.meaning}") + _comment(
        f"{default}; rule: {rule_text(k, annotation)}. Find it: {k.find}", "  ")
    if given:
        lines.append(f"{fname} = {literal(value)}" + ("   # required" if k.default is REQUIRED else ""))
    elif isinstance(k.default, NoDefault) or (isinstance(k.default, Derived) and not k.default.shown):
        pass       # no value to show: absent means "none", or the default depends on the file's name
    else:
        lines.append(f"# {fname} = {literal(value)}")
    if alt is not None:
        lines += _comment(f"or, instead of {fname}: {alt.name} = {literal(alt.from_key(value))} ({alt.unit}: "
                          f"{alt.meaning[0].lower()}{alt.meaning[1:]})")
    return lines


def template(params: Params, source: str, only_required: bool = False) -> str:
    """A complete, commented params file; the keys ``params`` was given are set (only the required ones
    with ``only_required``), every other key is commented out at its default."""
    defaulted = {k for k, _, _ in params.defaults}
    lu = params.scenario.length_unit
    values = "the source's values (required ones marked)" if not only_required else \
        "its required keys, with an example joint's values: replace each with your joint's"
    out = [
        "# A pam-ftc params file: every key with its unit, default, rule, meaning and how to find its value.",
        f"# Written by `python -m derivation --template` from {source}.",
        *_comment(f"Active lines are {values}. Every other key is commented out at its default: uncomment and "
                  "edit a line to change it. An optional section may be left out whole.")[0:],
        f"# Units: SI, lengths in {lu} ([scenario] length_unit); angles in rad, time in s, voltages in V.",
        "# Check a file with `python -m derivation --params F` (--strict: exit 3 on plausibility warnings).",
    ]
    for name, cls in SECTIONS.items():
        section = getattr(params, name)
        fields = keys_of(cls)
        present = section is not None and (not only_required or any(k.default is REQUIRED for k, _ in fields.values()))
        if section is None or not present:
            section = section_defaults(params, name)
        out += ["", f"[{name}]" if present else f"# [{name}]"]
        doc = " ".join((cls.__doc__ or "").split(":", 1)[-1].split())
        out += ["#" + line for line in _comment(doc)]     # "## ": a section's description, never a key
        for fname, (k, annotation) in fields.items():
            given = present and f"{name}.{fname}" not in defaulted and (not only_required or k.default is REQUIRED)
            out += _key_lines(fname, k, annotation, getattr(section, fname), given, lu)
    return "\n".join(out) + "\n"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def keys_table() -> str:
    """Every key of every section as one Markdown table: section, key, unit, default, rule, meaning."""
    rows = ["| section | key | unit | default | rule | meaning |", "|---|---|---|---|---|---|"]
    for name, cls in SECTIONS.items():
        sec = f"`[{name}]`" + ("" if name in REQUIRED_SECTIONS else " (optional)")
        for fname, (k, annotation) in keys_of(cls).items():
            names = f"`{fname}`" + (f" or `{k.alternative.name}` ({k.alternative.unit})" if k.alternative else "")
            rows.append("| " + " | ".join(_cell(c) for c in (
                sec, names, _unit(k, "m"), default_text(k), rule_text(k, annotation),
                f"{k.meaning} {k.find}")) + " |")
    return "\n".join(rows) + "\n"


def readme_table(readme: str) -> str | None:
    """The table between the README's markers, or None when the markers are missing."""
    if TABLE_BEGIN not in readme or TABLE_END not in readme:
        return None
    return readme.split(TABLE_BEGIN, 1)[1].split(TABLE_END, 1)[0].strip("\n") + "\n"
