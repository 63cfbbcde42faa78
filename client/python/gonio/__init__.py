"""gonio: spectral BRDF/BTDF databases, materials and jobs from Python.

    import gonio
    db = gonio.run("thin-film-310.5", theta=[0, 30], rays=2000)   # embedded, no setup
    nm = db.wavelengths
    R, T = db.albedo(0)
    f = db.eval(wi, wo)            # (N, 2) degrees or (N, 3) unit vectors -> (N, bins) 1/sr

A coordinator: ``c = gonio.Client("host:50051")``, ``job = c.submit(material, theta=[0])``,
``for s in c.watch(job): ...``, ``c.download(job, "film.db")``, ``gonio.open("film.db")``.
"""

import os
import tempfile

from . import errors
from ._gonio import Client, Database, Material, WatchStream, __version__, preset_text, presets
from ._gonio import _run, set_log_level
from .errors import Error, NotFoundError, RpcError
from . import colour

__all__ = ["Client", "Database", "Error", "Material", "NotFoundError", "RpcError", "colour",
           "open", "plot", "presets", "preset_text", "run"]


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
