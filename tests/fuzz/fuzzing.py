"""How much the fuzz tests fuzz: a few hundred inputs per target in ``make test``, at least 10,000
in ``make fuzz`` (``ROADEST_FUZZ_EXAMPLES``), and the corpus of inputs that once failed."""

from __future__ import annotations

import os
from pathlib import Path

from hypothesis import HealthCheck, settings

#: formats python-can reads for the replay (besides candump text, read by our own reader)
PYTHON_CAN_FORMATS = ("asc", "blf", "trc", "csv", "db", "log.gz")
#: inputs per target in ``make test``
DEFAULT_EXAMPLES = 200
CORPUS = Path(__file__).parent / "corpus"


def examples(default: int = DEFAULT_EXAMPLES) -> int:
    return int(os.environ.get("ROADEST_FUZZ_EXAMPLES", "0")) or default


def fuzz_settings(default_examples: int = DEFAULT_EXAMPLES) -> settings:
    """Deterministic in ``make test`` (the same inputs every run); random in ``make fuzz``, where a
    failure is printed with the input to add to :data:`CORPUS`."""
    fuzzing = bool(os.environ.get("ROADEST_FUZZ_EXAMPLES"))
    return settings(
        max_examples=examples(default_examples),
        deadline=None,
        derandomize=not fuzzing,
        database=None,
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.function_scoped_fixture,
        ],  # fmt: skip
    )


def corpus(target: str) -> list[Path]:
    """The saved inputs of ``target`` (``corpus/<target>/*``)."""
    directory = CORPUS / target
    return sorted(p for p in directory.iterdir() if p.is_file()) if directory.is_dir() else []
