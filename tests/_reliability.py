"""Harness of the bad-input property tests: every call either succeeds with checked output or
raises ValueError / TypeError / OSError whose message names the argument; anything else
(a Rust panic surfaces as pyo3's ``PanicException``, a ``BaseException``) fails the test.

Every call is counted per entry point; ``tests/conftest.py`` prints the counts at the end of
the session (the figures RELIABILITY.md quotes).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

#: entry point -> calls made; and -> calls that raised a clean, named error
CALLS: Counter[str] = Counter()
REJECTED: Counter[str] = Counter()
#: calls that ended in anything but success or ValueError/TypeError/OSError (must stay 0)
CRASHES: Counter[str] = Counter()

ALLOWED = (ValueError, TypeError, OSError)


def _names(msg: str, names: Iterable[str]) -> bool:
    return any(re.search(rf"(?<![\w]){re.escape(n)}(?![\w])", msg) for n in names)


def check(
    entry: str,
    fn: Callable[..., Any],
    *args: Any,
    names: Iterable[str],
    must_succeed: bool = False,
    validate: Callable[[Any], None] | None = None,
    **kwargs: Any,
) -> tuple[bool, Any]:
    """Call ``fn(*args, **kwargs)``; return ``(True, result)`` or ``(False, exception)``.

    A raised ValueError/TypeError/OSError must name one of ``names`` (unless ``must_succeed``,
    in which case raising at all fails); a successful result is passed to ``validate``.
    """
    names = tuple(names)
    CALLS[entry] += 1
    try:
        out = fn(*args, **kwargs)
    except ALLOWED as exc:
        REJECTED[entry] += 1
        if must_succeed:
            raise AssertionError(f"{entry}: valid input rejected: {type(exc).__name__}: {exc}") from exc
        msg = str(exc)
        assert _names(msg, names), f"{entry}: {type(exc).__name__} does not name any of {names}: {msg!r}"
        return False, exc
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:  # PanicException, warnings-as-errors, AttributeError, ...
        CRASHES[entry] += 1
        raise AssertionError(f"{entry}: crashed with {type(exc).__module__}.{type(exc).__name__}: {exc}") from exc
    if validate is not None:
        validate(out)
    return True, out


def finite_shape(shape: tuple[int, ...]) -> Callable[[Any], None]:
    """A validator: a float64 ndarray of ``shape`` with only finite values."""

    def validate(out: Any) -> None:
        arr = np.asarray(out)
        assert arr.shape == shape, f"expected shape {shape}, got {arr.shape}"
        assert arr.dtype == np.float64, f"expected float64, got {arr.dtype}"
        assert np.isfinite(arr).all(), f"non-finite output {arr!r}"

    return validate
