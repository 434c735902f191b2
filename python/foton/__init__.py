"""foton from Python: load Mitsuba 3 (and 0.6) XML scenes, render them, compare images.

    import foton
    scene = foton.load("scenes/cornell-box.xml")
    image = scene.render(integrator="sppm", spp=16, seed=1)    # numpy (H, W, 3) float32
    foton.compare(image, "ref.exr")["rmse"]

A render takes the same parameter names as the scene file's ``<integrator>`` (``photon_count``,
``max_depth``, ``radius_factor``, …) as keyword arguments, and gives bitwise the image of
``foton render`` for the same scene, seed and count. The GIL is released while it renders;
Ctrl-C stops it after the current pass and returns the passes finished. Errors in a scene
or a request raise :class:`SceneError`, which says where in the file they are.
"""

from __future__ import annotations

import os
import warnings
from typing import Callable, Optional, Tuple, Union

import numpy as np

from . import _foton
from ._foton import SceneError

__all__ = ["INDEPENDENT_PASSES", "INTEGRATORS", "Scene", "SceneError", "compare", "load", "merge", "read_image", "write_image"]

#: The integrators foton has, by the names scene files use.
INTEGRATORS = tuple(_foton.INTEGRATORS)

#: Those whose passes are independent: they render ``passes=(a, b)`` and merge
#: (``foton merge``, :func:`foton.ray.render`).
INDEPENDENT_PASSES = tuple(_foton.INDEPENDENT_PASSES)

PathLike = Union[str, "os.PathLike[str]"]
ImageLike = Union[np.ndarray, PathLike]


def _text(value: object) -> str:
    """A parameter's value as the scene file would write it (``true``, ``0.5``, ``grid``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return str(value)
    raise TypeError(f"a parameter must be a bool, int, float or str, not {type(value).__name__}")


def _array(data: bytes, width: int, height: int) -> np.ndarray:
    return np.frombuffer(data, dtype="<f4").reshape(height, width, 3).copy()


def _bytes(image: np.ndarray) -> bytes:
    """An image's float32 values as the native module takes them."""
    return np.ascontiguousarray(image, dtype="<f4").tobytes()


def _image(image: ImageLike) -> np.ndarray:
    """An image as a (H, W, 3) float32 array: an array as it is, a path read from its file."""
    if isinstance(image, (str, os.PathLike)):
        return read_image(image)
    a = np.asarray(image, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"an image must have shape (height, width, 3), not {a.shape}")
    return a


class Scene:
    """A loaded scene: its film, camera, shapes, lights and its own integrator."""

    def __init__(self, native: "_foton.Scene_", path: str):
        self._native = native
        self.path = path

    @property
    def size(self) -> Tuple[int, int]:
        """The film's (width, height) in pixels."""
        return self._native.size

    @property
    def integrator(self) -> str:
        """The name of the scene file's own integrator (``path`` when it names none)."""
        return self._native.integrator

    def info(self) -> str:
        """What ``foton info`` prints: film, camera, integrator, shapes, BSDFs, lights, bounds."""
        return self._native.info()

    def __repr__(self) -> str:
        w, h = self.size
        return f"<foton.Scene {self.path!r} {w}×{h}>"

    def render(
        self,
        integrator: Optional[str] = None,
        spp: Optional[int] = None,
        passes: Optional[Tuple[int, int]] = None,
        seed: Optional[int] = None,
        time_limit: Optional[float] = None,
        target_error: Optional[float] = None,
        threads: Optional[int] = None,
        progress: Optional[Callable[[int, int], object]] = None,
        state: Optional[PathLike] = None,
        **params: object,
    ) -> np.ndarray:
        """Renders the scene and returns the image, a (height, width, 3) float32 array.

        integrator: a name from :data:`INTEGRATORS` to use with its defaults and ``params``
            instead of the scene's own (whose properties ``params`` then override).
        spp: samples per pixel, or passes (default: the scene's sampler).
        passes: ``(a, b)``, passes a to b (from 1, both included) of an integrator in
            :data:`INDEPENDENT_PASSES`, instead of ``spp``.
        seed: seed of the random numbers (default: the scene's sampler seed).
        time_limit: stop after this many seconds, keeping the finished passes.
        target_error: stop once the noise estimated from the passes' spread is at most
            this RMSE (integrators in :data:`INDEPENDENT_PASSES`).
        threads: threads to render on (default: all cores).
        progress: called as ``progress(done, total)`` on this thread as passes finish
            (e.g. a tqdm bar's update); an exception it raises stops the render and is raised.
        state: a path to write the render to, as ``foton render -o PATH`` does: an EXR
            holds the passes' sums (or ``sppm``'s statistics), which ``foton merge`` and
            ``foton render --resume`` read.
        params: integrator parameters by their scene-file names, e.g. ``photon_count=100000``.

        Ctrl-C (KeyboardInterrupt) stops the render after its current pass; the passes
        finished are returned, with a warning saying how many.
        """
        native_params = [(k, _text(v)) for k, v in params.items()]
        data, w, h, done, dropped, interrupted = self._native.render(
            integrator,
            spp,
            None if passes is None else (int(passes[0]), int(passes[1])),
            seed,
            time_limit,
            target_error,
            threads,
            native_params,
            progress,
            None if state is None else os.fspath(state),
        )
        if interrupted:
            warnings.warn(f"render interrupted: the image holds the {done} passes finished", stacklevel=2)
        if dropped:
            warnings.warn(f"{dropped} samples were NaN or infinite and were dropped", stacklevel=2)
        return _array(data, w, h)


def load(path: PathLike, **defines: object) -> Scene:
    """Loads a Mitsuba 3 or 0.6 XML scene; ``defines`` set its ``<default>`` parameters
    (as ``foton render -D name=value``). Raises :class:`SceneError`, with ``file``, ``line``
    and ``column``, for a file foton cannot read or find."""
    path = os.fspath(path)
    native = _foton.load(path, {k: _text(v) for k, v in defines.items()})
    return Scene(native, path)


def compare(image: ImageLike, reference: ImageLike) -> dict:
    """``foton compare``'s measures of ``image`` against ``reference`` (arrays or paths):
    ``rmse``, ``rel_mse`` (relative MSE, (a − b)² / (b² + 0.01)) and ``mean_ratio``."""
    a, b = _image(image), _image(reference)
    if a.shape != b.shape:
        raise ValueError(f"the images differ in size: {a.shape} and {b.shape}")
    h, w, _ = a.shape
    rmse, rel_mse, mean_ratio = _foton.compare(_bytes(a), _bytes(b), w, h)
    return {"rmse": rmse, "rel_mse": rel_mse, "mean_ratio": mean_ratio}


def read_image(path: PathLike) -> np.ndarray:
    """Reads an EXR, PFM, PNG or HDR image as a (height, width, 3) float32 array."""
    data, w, h = _foton.read_image(os.fspath(path))
    return _array(data, w, h)


def write_image(path: PathLike, image: np.ndarray) -> None:
    """Writes a (height, width, 3) image as EXR (float32), PFM or PNG, by the extension."""
    a = _image(image)
    h, w, _ = a.shape
    _foton.write_image(os.fspath(path), _bytes(a), w, h)


def merge(parts, output: Optional[PathLike] = None) -> Tuple[np.ndarray, str]:
    """Merges EXRs of passes (``state=`` of renders with ``passes=``) as ``foton merge``:
    returns the image of all their passes and the passes it holds as text; ``output``, if
    given, receives the merged EXR."""
    data, w, h, held = _foton.merge([os.fspath(p) for p in parts], None if output is None else os.fspath(output))
    return _array(data, w, h), held
