"""bibr_tui/serve.py overrides private parts of textual-serve (``Server._make_app``,
``Server._process_messages``, ``AppService._open_app_process``, and uses ``_build_environment``,
``_process``, ``_stdin``). pyproject.toml pins textual-serve to the range in which they are as
serve.py expects (1.1.0-1.1.3 checked); this test fails, naming what changed, when an installed
release differs — before a browser session silently runs textual-serve's own code instead of ours."""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from importlib.metadata import version

import pytest

# (found, not imported: every xdist worker collects this module and one of them runs it; textual-serve
# imports aiohttp, 0.35 CPU s)
if importlib.util.find_spec("textual_serve") is None:
    pytest.skip("could not import 'textual_serve' (the web extra)", allow_module_level=True)

#: textual-serve's classes by the names the tables below use
OWNERS = {"Server": "textual_serve.server", "AppService": "textual_serve.app_service"}
#: the private methods serve.py overrides or calls, with the parameters it relies on
EXPECTED = {
    ("Server", "_make_app"): ["self"],
    ("Server", "_process_messages"): ["self", "websocket", "app_service"],
    ("AppService", "_open_app_process"): ["self", "width", "height"],
    ("AppService", "_build_environment"): ["self", "width", "height"],
}
#: where textual-serve itself calls them: if these calls go, our overrides are never reached
CALLS = {
    ("Server", "serve"): "self._make_app()",
    ("Server", "handle_websocket"): "self._process_messages(websocket, app_service)",
    ("AppService", "start"): "self._open_app_process(width, height)",
}


def _class(name: str) -> type:
    return getattr(importlib.import_module(OWNERS[name]), name)


def test_the_installed_textual_serve_is_in_the_pinned_range():
    import tomllib
    from pathlib import Path

    from packaging.requirements import Requirement

    project = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())["project"]
    reqs = [*project["dependencies"], *(r for extra in project["optional-dependencies"].values() for r in extra)]
    pinned = [Requirement(r) for r in reqs if Requirement(r).name == "textual-serve"]
    assert len(pinned) >= 2, "pyproject.toml: textual-serve in the web and the test extras"
    assert {str(r.specifier) for r in pinned} == {"<1.2,>=1.1"}
    for req in pinned:
        assert version("textual-serve") in req.specifier, (version("textual-serve"), str(req))


@pytest.mark.parametrize(("owner_name", "name"), list(EXPECTED))
def test_the_private_methods_serve_py_overrides_are_there_with_their_signature(owner_name, name):
    owner = _class(owner_name)
    method = getattr(owner, name, None)
    assert method is not None, f"textual-serve {version('textual-serve')}: {owner.__name__}.{name} is gone"
    params = list(inspect.signature(method).parameters)
    assert params == EXPECTED[(owner_name, name)], \
        f"textual-serve {version('textual-serve')}: {owner.__name__}.{name}{inspect.signature(method)} changed"
    if name == "_open_app_process":
        defaults = {k: p.default for k, p in inspect.signature(method).parameters.items() if k != "self"}
        assert defaults == {"width": 80, "height": 24}


@pytest.mark.parametrize(("owner_name", "name"), list(CALLS))
def test_textual_serve_still_calls_them(owner_name, name):
    source = inspect.getsource(getattr(_class(owner_name), name))
    call = CALLS[(owner_name, name)]
    assert call in source, f"textual-serve {version('textual-serve')}: {owner_name}.{name} no longer calls {call}"


def test_the_app_service_keeps_the_process_and_stdin_where_our_override_puts_them():
    """StudyAppService._open_app_process sets ``self._process`` and ``self._stdin`` as textual-serve's does;
    the rest of AppService (send_bytes, stop) reads them there."""
    AppService = _class("AppService")
    source = inspect.getsource(AppService)
    for attr in ("self._process", "self._stdin"):
        assert attr in inspect.getsource(AppService._open_app_process), attr
        assert source.count(attr) > 1, f"{attr} is not read outside _open_app_process any more"


def test_serve_py_overrides_exactly_these():
    from bibr_tui import serve

    AppService, Server = _class("AppService"), _class("Server")
    assert serve.StudyAppService._open_app_process is not AppService._open_app_process
    server = next(c for c in vars(serve).values() if isinstance(c, type) and issubclass(c, Server) and c is not Server)
    for name in ("_make_app", "_process_messages"):
        assert getattr(server, name) is not getattr(Server, name), name
