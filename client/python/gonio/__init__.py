"""gonio: spectral BRDF/BTDF databases, materials and jobs from Python.

    import gonio
    db = gonio.run("thin-film-310.5", theta=[0, 30], rays=2000)   # embedded, no setup
    nm = db.wavelengths
    R, T = db.albedo(0)
    f = db.eval(wi, wo)            # (N, 2) degrees or (N, 3) unit vectors -> (N, bins) 1/sr

A coordinator: ``c = gonio.Client("host:50051")``, ``job = c.submit(material, theta=[0])``,
``for s in c.watch(job): ...``, ``c.download(job, "film.db")``, ``gonio.open("film.db")``.
"""

import builtins
import contextlib
import json
import os
import tempfile

from . import errors
from ._gonio import Client, Database, Material, WatchStream, __version__, preset_text, presets
from ._gonio import _command_json, _run, set_log_level
from .errors import Error, NotFoundError, RpcError
from . import colour

__all__ = ["Client", "Database", "Error", "Material", "NotFoundError", "RpcError", "colour",
           "design", "measure", "open", "plot", "presets", "preset_text", "run", "sweep"]


def open(path):  # noqa: A001 - the name the issue asks for, gonio.open("film.db")
    """Reads a BRDF database file; returns a :class:`Database`."""
    return Database(os.fspath(path))


def run(material, theta=None, phi=None, rays=None, wavelengths=None, seed=None, out=None,
        threads=0, progress=None):
    """Runs a job in this process, as ``gonio run`` does, and returns its :class:`Database`.

    material: a :class:`Material` or the name of a preset or a material file. theta, phi: incident
    angles in degrees (a number or a list); rays, wavelengths, seed as the CLI's flags (None: the
    defaults). out: where to write the database (None: a temporary file, removed once read).
    threads: worker threads (0: all cores). progress: called with each status dict.
    """
    if out is not None:
        _run(material, os.fspath(out), theta=theta, phi=phi, rays=rays, wavelengths=wavelengths,
             seed=seed, threads=threads, progress=progress)
        return Database(os.fspath(out))
    with tempfile.TemporaryDirectory(prefix="gonio-py-") as tmp:
        path = os.path.join(tmp, "run.db")
        _run(material, path, theta=theta, phi=phi, rays=rays, wavelengths=wavelengths,
             seed=seed, threads=threads, progress=progress)
        return Database(path)


def _numbers(values):
    if isinstance(values, (int, float)):
        return repr(values)
    return ",".join(repr(v) for v in values)


def _plan_flags(theta=None, rays=None, wavelengths=None, seed=None, threads=0):
    flags = []
    if theta is not None:
        flags += ["--theta", _numbers(theta)]
    for flag, value in (("--rays", rays), ("--wavelengths", wavelengths), ("--seed", seed)):
        if value is not None:
            flags += [flag, str(value)]
    if threads:
        flags += ["--threads", str(threads)]
    return flags


@contextlib.contextmanager
def _material_arg(material):
    """A preset name or file path as is; a :class:`Material` written to a temporary file."""
    if isinstance(material, Material):
        with tempfile.TemporaryDirectory(prefix="gonio-py-") as tmp:
            path = os.path.join(tmp, "material.textproto")
            with builtins.open(path, "w") as f:
                f.write(material.to_text())
            yield path
    else:
        yield os.fspath(material)


def measure(db, observer="10", samples=None, only=None, compare=None):
    """The instrument readings of a database, as ``gonio measure DB --json``: a dict with gloss
    {"20", "60", "85"} in GU, haze {e430_20, d4039}, multiangle {incidence_deg, aspecular_deg,
    lab, illuminant, observer}, flop_index, specular (and compare with ``compare=OTHER_DB``). only: a list of
    "gloss", "multiangle", "specular". ValueError for a database lacking the angles."""
    args = ["measure", os.fspath(db), "--json", "--observer", str(observer)]
    if samples is not None:
        args += ["--samples", str(samples)]
    if only is not None:
        args += ["--only", only if isinstance(only, str) else ",".join(only)]
    if compare is not None:
        args += ["--compare", os.fspath(compare)]
    return json.loads(_command_json(args))


def sweep(material, set, out, theta=None, rays=None, wavelengths=None, seed=None, threads=0,
          samples=None, coordinator=None):  # noqa: A002 - the CLI's --set
    """Runs every variant of a parameter grid, as ``gonio sweep MATERIAL --set ... -o OUT --json``,
    and returns its dict (material, sweep_id, parameters, runs: [{value, values, database,
    measure}]). set: {FIELD: [V1, V2, ...]} (several fields make a grid). Embedded, or on a
    coordinator when ``coordinator="host:port"``."""
    with _material_arg(material) as m:
        args = ["sweep", m, "-o", os.fspath(out), "--json", "--quiet"]
        for field, values in set.items():
            args += ["--set", f"{field}={_numbers(values)}"]
        args += _plan_flags(theta, rays, wavelengths, seed, threads)
        if samples is not None:
            args += ["--samples", str(samples)]
        if coordinator is not None:
            args += ["--coordinator", coordinator]
        return json.loads(_command_json(args))


def design(material, vary, target=None, target_db=None, rays=None, wavelengths=None, seed=None,
           grid=None, max_local=None, threads=0, samples=None, method=None):
    """Inverse design, as ``gonio design MATERIAL --vary FIELD=LO:HI ... --json``: the dict with
    values {FIELD: value}, residual, evaluations, confirmation_residual, path (and with a readings
    target colour_residual, gloss_residual). vary: {FIELD: (LO, HI)}. target: readings as
    :func:`measure` returns them (a dict, or the JSON text); or target_db: a database path.
    method: "search" (the default) or "surface" (with a readings target: the noise-weighted
    response surface, which adds method and readings to the dict)."""
    with _material_arg(material) as m:
        args = ["design", m, "--json"]
        for field, (lo, hi) in vary.items():
            args += ["--vary", f"{field}={lo!r}:{hi!r}"]
        if target is not None:
            args += ["--target", target if isinstance(target, str) else json.dumps(target)]
        if target_db is not None:
            args += ["--target-db", os.fspath(target_db)]
        args += _plan_flags(None, rays, wavelengths, seed, threads)
        for flag, value in (("--grid", grid), ("--max-local", max_local), ("--samples", samples),
                            ("--method", method)):
            if value is not None:
                args += [flag, str(value)]
        return json.loads(_command_json(args))


def __getattr__(name):
    # gonio.plot imports Matplotlib, which takes a while: only when asked for.
    if name == "plot":
        from . import plot
        return plot
    raise AttributeError(f"module 'gonio' has no attribute {name!r}")


def _material_proto(self):
    """The material as its protobuf Python class (gonio.material_pb2.Material), a copy."""
    from . import material_pb2
    return material_pb2.Material.FromString(self.to_bytes())


def _material_from_proto(message):
    """A :class:`Material` from a gonio.material_pb2.Material, validated (ValueError naming the
    field)."""
    return Material.from_bytes(message.SerializeToString())


Material.proto = property(_material_proto)
Material.from_proto = staticmethod(_material_from_proto)
