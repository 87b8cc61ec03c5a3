"""Loading a YAML file into a scenario dataclass (Drake's ``yaml_load_typed``) with typed errors."""

from __future__ import annotations

from pathlib import Path

from drake_grasp.errors import InvalidInputError


def load_typed_yaml(path, schema, *, kind: str, fit_kind: str | None = None):
    """``schema`` read from ``path`` over its defaults (fields left out keep them).

    Args:
        path: the YAML file.
        schema: the dataclass (it must construct with no arguments).
        kind: how a missing file is named ("scenario file": "scenario file X does not exist").
        fit_kind: how a file that does not fit the schema is named (default ``kind``).

    Raises:
        InvalidInputError: a missing file, an unknown key or a value of the wrong type (the
            message names the field). Ranges are the schema's own ``validate``.
    """
    from pydrake.common.yaml import yaml_load_typed

    path = Path(path)
    if not path.is_file():
        raise InvalidInputError(f"{kind} {path} does not exist")
    try:
        return yaml_load_typed(schema=schema, filename=str(path), defaults=schema())
    except Exception as exc:  # yaml_load_typed raises RuntimeError/TypeError with a message
        raise InvalidInputError(f"{fit_kind or kind} {path} does not fit the {schema.__name__} schema: {exc}") from exc
