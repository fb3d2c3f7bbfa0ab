"""Type stubs of the compiled binding (crates/couplersim-py)."""

from collections.abc import Callable, Iterable
from typing import Any

__version__: str

class CouplerSimError(Exception): ...

class ModelError(CouplerSimError):
    path: str
    reason: str

class SimulationError(CouplerSimError):
    kind: str
    time_s: float
    location: str | None

class Cancelled(CouplerSimError):
    time_s: float

def simulate_json(
    model_json: str, options_json: str, progress: Callable[[float], Any] | None = None
) -> dict[str, Any]: ...
def simulate_many_stream(
    jobs: Iterable[tuple[int, str]],
    count: int,
    options_json: str,
    threads: int = 0,
    full: bool = False,
    on_result: Callable[[int, dict[str, Any]], Any] | None = None,
) -> None: ...
def validate_json(model_json: str) -> None: ...
def canonical_model_json(model_json: str) -> str: ...
def schema_version() -> str: ...
def branch_names() -> dict[int, str]: ...
