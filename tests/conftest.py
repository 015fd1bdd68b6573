"""Shared fixtures. Every test runs with its own data dir: nothing touches the user's real one."""

from __future__ import annotations

import json
from importlib.resources import files

import pytest


@pytest.fixture(autouse=True)
def _private_data_dir(tmp_path, monkeypatch):
    data = tmp_path / "bibr-data"
    monkeypatch.setenv("BIBR_TUI_DATA_DIR", str(data))
    return data


@pytest.fixture
def data_dir(_private_data_dir):
    return _private_data_dir


@pytest.fixture(scope="session")
def session_validator():
    import jsonschema

    schema = json.loads(files("bibr_tui").joinpath("schema/session.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)
