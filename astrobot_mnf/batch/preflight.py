"""Checks a batch makes before its first field, and what a resume must match.

A batch that stops after hours on field 731 because one targets file is malformed,
or that plans every field from a start that collides, wastes the whole run. So
before anything is planned: the start configuration of the layout is checked for
every buffer the batch uses, and every targets file is read, matched to the
layout and assigned — all bad files are reported together, in one line.

Resuming compares the settings (:meth:`BatchSpec.identity`) with one change: a
targets file is identified by its name and position only, and each finished field
stores the SHA-256 of the file it was planned from. Fixing a file whose field never
ran therefore resumes; changing one whose field is in the file is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from astrobot_mnf.errors import InputError

#: Summary key under which a finished field keeps its targets file's digest.
DIGEST_KEY = "targets_sha256"


def file_digest(path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", str(path)) from None


def _buffers(spec) -> list[float]:
    from astrobot_mnf.coordination.config import RunConfig

    return sorted(
        {
            RunConfig.from_dict({**spec.config, **spec.run_params(combo)}).buffer_mm
            for combo in spec.combos()
        }
    )


def check_batch_inputs(spec, force: bool = False) -> list[str]:
    """Validate the layout start and every targets file of ``spec``; return the digests.

    Parameters
    ----------
    spec : BatchSpec
    force : bool
        Accept targets files made for another layout.

    Returns
    -------
    list of str
        SHA-256 of each targets file, in ``spec.targets`` order (empty without files).

    Raises
    ------
    InputError
        The start configuration collides, or some targets files cannot be used
        (how many, and the first one's problem).
    """
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.layout import layout_from_dict
    from astrobot_mnf.layout.checks import check_start
    from astrobot_mnf.progress import stage
    from astrobot_mnf.targets import (
        assign_targets,
        check_layout_match,
        load_targets,
        require_usable,
    )

    layout = layout_from_dict(spec.layout)
    models = [CollisionModel(layout, buffer=b) for b in _buffers(spec)]
    for model in models:
        check_start(model)
    if spec.targets:
        stage("checking %d targets files", len(spec.targets))
    bad = []
    for path in spec.targets:
        try:
            targets = load_targets(path)
            check_layout_match(targets, layout, str(path), force)
            for model in models:
                require_usable(assign_targets(model, targets), str(path))
        except InputError as exc:
            bad.append(str(exc))
    if bad:
        many = f"{len(bad)} of {len(spec.targets)} targets files cannot be used; first: "
        raise InputError(f"--targets-dir: {many if len(bad) > 1 else ''}{bad[0]}")
    return [file_digest(p) for p in spec.targets]


def resume_identity(spec) -> dict:
    """``spec.identity()`` with targets files named, not hashed (see the module notes)."""
    ident = spec.identity()
    if spec.targets:
        ident["targets"] = [os.path.basename(str(p)) for p in spec.targets]
    return ident


def check_finished_targets(h5file, spec, digests: list[str]) -> None:
    """Refuse to resume when a targets file changed after its field was planned.

    Parameters
    ----------
    h5file : h5py.File
        The open batch file.
    spec : BatchSpec
    digests : list of str
        Current digests, as :func:`check_batch_inputs` returns them.

    Raises
    ------
    InputError
        Naming the changed file and its field.
    """
    if not spec.targets:
        return
    for g in h5file["fields"].values():
        if not g.attrs.get("finished", False):
            continue
        summary = json.loads(g.attrs["summary_json"])
        was = summary.get(DIGEST_KEY)
        k = int(g.attrs["field"])
        if was is not None and 0 <= k < len(digests) and was != digests[k]:
            raise InputError(
                f"{spec.targets[k]}: changed since field {k} was planned from it; "
                "restore it, or choose another --out to plan the new version"
            )
