"""Named parameter presets: the built-in ones of `sim.params.PRESETS` and those saved as files.

A saved preset is `<folder>/NAME.json` (NAME: letters, digits, `_` and `-`, at most 64), a JSON
object ``{"base": "mk2", "params": {"C_d": 0.71, "r_cg": [0.027, 0, 0.06]}, "note": "..."}``:
`params` are overrides by key (SI, as a scenario's `params`) on the built-in preset `base`
(default "mk2"); other keys (a note: where the values came from) are kept but not read. An object
with neither `base` nor `params` is itself the overrides, on "mk2": the `params.json` that
`airship-gs identify --out DIR` writes (a scenario's `params`) is a preset as it is, copied into
the folder under a name.
The folder is `<data_dir>/presets/`: the server's data folder, and for the command line
`$AIRSHIP_GS_DATA_DIR/presets` (`./data/presets` when unset, `serve`'s default data folder).
A built-in name always means the built-in preset; a file of that name is not read.

sim/ does no I/O: the files are read here, and a saved preset becomes what `sim.params`
understands, a built-in base and overrides (`resolve`).
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from sim.params import PRESETS, ParamError, Params, load_params
from telemetry.documents import loads_json

NAME_PATTERN = r"[A-Za-z0-9_-]{1,64}"
_NAME = re.compile(NAME_PATTERN)
DATA_DIR_ENV = "AIRSHIP_GS_DATA_DIR"
DEFAULT_DATA_DIR = Path("data")  # server.settings.Settings.data_dir's default
MAX_FILE_BYTES = 1_000_000


class PresetError(ParamError):
    """A preset that cannot be used or saved; the message starts with the field ("preset: ...")."""


@dataclass(frozen=True)
class Preset:
    """One named preset: `params` are the overrides on the built-in preset `base`."""

    name: str
    base: str
    params: dict[str, Any] = field(default_factory=dict)
    builtin: bool = False
    path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # the file's other keys (a note, its source)

    def overrides(self) -> dict[str, Any]:
        """Every override on the Mk-II's values: the base's, then this preset's."""
        return {**PRESETS[self.base], **self.params}

    def to_dict(self) -> dict[str, Any]:
        """The preset as GET /api/presets lists it."""
        out = {"name": self.name, "builtin": self.builtin, "base": self.base, "params": self.params}
        return {**out, **({"note": self.extra["note"]} if isinstance(self.extra.get("note"), str) else {})}


def default_folder() -> Path:
    """The command line's preset folder: `$AIRSHIP_GS_DATA_DIR/presets`, else `data/presets`."""
    return Path(os.environ.get(DATA_DIR_ENV) or DEFAULT_DATA_DIR) / "presets"


def check_name(name: Any) -> str:
    """A preset name a file may have; PresetError("name: ...") otherwise."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise PresetError(f"name: must be 1 to 64 letters, digits, _ or -, got {name!r:.80}")
    return name


def _folder(folder: Path | str | None) -> Path:
    return default_folder() if folder is None else Path(folder)


def _from_document(name: str, path: Path, doc: Any) -> Preset:
    """A saved preset from its parsed file, checked: a known base and overrides it accepts."""
    if not isinstance(doc, dict):
        raise PresetError(f"preset: {path}: expected a JSON object of parameter overrides")
    if "base" not in doc and "params" not in doc:  # the bare overrides (identify's params.json)
        doc = {"base": "mk2", "params": doc}
    base, params = doc.get("base", "mk2"), doc.get("params")
    if not isinstance(base, str) or base not in PRESETS:
        raise PresetError(f"preset: {path}: base must be a built-in preset ({', '.join(PRESETS)}), got {base!r:.80}")
    if not isinstance(params, dict):
        raise PresetError(f"preset: {path}: `params` must be an object of parameter overrides")
    try:
        load_params(base, params)
    except ParamError as exc:
        raise PresetError(f"preset: {path}: params.{exc}") from None
    extra = {k: v for k, v in doc.items() if k not in ("base", "params")}
    return Preset(name, base, params, builtin=False, path=path, extra=extra)


def read_file(path: Path | str, name: str | None = None) -> Preset:
    """The preset in one file (a saved preset, or identify's params.json); PresetError naming it."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            text = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise PresetError(f"preset: {path}: {exc.strerror}") from None
    if len(text) > MAX_FILE_BYTES:
        raise PresetError(f"preset: {path}: larger than {MAX_FILE_BYTES} bytes")
    try:
        doc = loads_json(text)
    except ValueError as exc:
        raise PresetError(f"preset: {path}: {exc}") from None
    return _from_document(name or path.stem, path, doc)


def get(name: str, folder: Path | str | None = None) -> Preset:
    """The preset called `name`: built-in, else `<folder>/NAME.json`; PresetError("preset: ...")."""
    if not isinstance(name, str):
        raise PresetError(f"preset: expected a name, got {name!r:.80}")
    if name in PRESETS:
        return Preset(name, name, {}, builtin=True)
    path = _folder(folder) / f"{name}.json"
    if not _NAME.fullmatch(name) or not path.is_file():
        saved = ", ".join(p.name for p in list_presets(folder) if not p.builtin) or "none"
        raise PresetError(f"preset: unknown preset {name!r:.80} (built-in: {', '.join(PRESETS)}; "
                          f"saved in {_folder(folder)}: {saved})")
    return read_file(path, name)


def resolve(name: str, overrides: Mapping[str, Any] | None = None,
            folder: Path | str | None = None) -> tuple[str, dict[str, Any]]:
    """`name` with `overrides` on top as what `sim.params.load_params` takes: (a built-in preset,
    overrides). A built-in name comes back as it is."""
    preset = get(name, folder)
    return preset.base, {**preset.params, **(overrides or {})}


def load(name: str = "mk2", overrides: Mapping[str, Any] | None = None,
         folder: Path | str | None = None) -> Params:
    """The Params of preset `name` (built-in or saved) with `overrides`; ParamError naming the key."""
    return load_params(*resolve(name, overrides, folder))


def list_presets(folder: Path | str | None = None) -> list[Preset]:
    """The built-in presets, then the saved ones by name; a file that cannot be used is left out
    (`problems` says why)."""
    return [*(Preset(n, n, {}, builtin=True) for n in PRESETS), *_saved(folder)[0]]


def problems(folder: Path | str | None = None) -> dict[str, str]:
    """The files of the folder that are not usable presets, by name: why."""
    return _saved(folder)[1]


def _saved(folder: Path | str | None) -> tuple[list[Preset], dict[str, str]]:
    found, bad = [], {}
    try:
        paths = sorted(_folder(folder).glob("*.json"))
    except OSError:
        return [], {}
    for path in paths:
        if path.stem in PRESETS or not _NAME.fullmatch(path.stem):
            continue
        try:
            found.append(read_file(path))
        except PresetError as exc:
            bad[path.stem] = str(exc).removeprefix("preset: ")
    return found, bad


def save(name: str, params: Mapping[str, Any], base: str = "mk2", folder: Path | str | None = None,
         note: str | None = None) -> Preset:
    """Write `<folder>/NAME.json` (whole or not at all), replacing a saved preset of that name.
    PresetError naming the field: a bad or built-in name (`name`), an unknown base (`base`), a
    refused override (`params.KEY`)."""
    check_name(name)
    if name in PRESETS:
        raise PresetError(f"name: {name!r} is a built-in preset and cannot be replaced")
    if not isinstance(base, str) or base not in PRESETS:
        raise PresetError(f"base: must be a built-in preset ({', '.join(PRESETS)}), got {base!r:.80}")
    if not isinstance(params, Mapping):
        raise PresetError("params: must be an object of parameter overrides")
    try:
        load_params(base, params)
    except ParamError as exc:
        raise PresetError(f"params.{exc}") from None
    doc: dict[str, Any] = {"base": base, "params": dict(params)}
    if note:
        doc["note"] = note
    target = _folder(folder)
    target.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=target)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(doc, f, indent=2)
            f.write("\n")
        os.replace(temporary, target / f"{name}.json")
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return Preset(name, base, dict(params), path=target / f"{name}.json",
                  extra={"note": note} if note else {})


def is_builtin(name: str) -> bool:
    return name in PRESETS


def expand_scenario(document: Any, folder: Path | str | None = None) -> Any:
    """A parsed scenario document whose `preset` names a saved preset, as the scenario format
    has it: `preset` its built-in base and `params` the saved overrides with the document's own
    on top. Other documents come back as they are (a bad one is the scenario check's to name)."""
    if not isinstance(document, dict):
        return document
    name = document.get("preset")
    if not isinstance(name, str) or name in PRESETS:
        return document
    preset = get(name, folder)
    own = document.get("params", {})
    params = {**preset.params, **own} if isinstance(own, dict) else own
    return {**document, "preset": preset.base, "params": params}
