"""Type stubs of foton's native module; ``foton`` wraps it (see its docstrings)."""

from typing import Callable, Dict, List, Optional, Tuple

INTEGRATORS: List[str]
INDEPENDENT_PASSES: List[str]

class SceneError(ValueError):
    """A scene or render request foton cannot take."""

    file: Optional[str]
    line: Optional[int]
    column: Optional[int]

class Scene_:
    @property
    def size(self) -> Tuple[int, int]: ...
    @property
    def integrator(self) -> str: ...
    def info(self) -> str: ...
    def check(self, integrator: Optional[str], passes: Tuple[int, int], params: List[Tuple[str, str]]) -> str: ...
    def render(
        self,
        integrator: Optional[str],
        spp: Optional[int],
        passes: Optional[Tuple[int, int]],
        seed: Optional[int],
        time_limit: Optional[float],
        target_error: Optional[float],
        threads: Optional[int],
        params: List[Tuple[str, str]],
        progress: Optional[Callable[[int, int], object]],
        state: Optional[str],
    ) -> Tuple[bytes, int, int, int, int, bool]: ...

def load(path: str, defines: Dict[str, str]) -> Scene_: ...
def compare(a: bytes, b: bytes, width: int, height: int) -> Tuple[float, float, float]: ...
def read_image(path: str) -> Tuple[bytes, int, int]: ...
def write_image(path: str, data: bytes, width: int, height: int) -> None: ...
def merge(parts: List[str], output: Optional[str]) -> Tuple[bytes, int, int, str]: ...
