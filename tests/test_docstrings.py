"""The public face's docstrings: numpydoc sections present and complete, examples that run.

In the style of python-control's ``tests/docstrings_test.py``: every name of
``inflarm_opt.__all__`` (but ``__version__``) is parsed with :mod:`numpydoc.docscrape` and
checked for a summary, its parameters (functions: each one of the signature documented, none
documented that the signature lacks), a Returns section (functions) and an Examples section;
then its doctest examples are run from the repository root (they read ``problems/*.yaml``).

numpydoc belongs in the ``test`` extra of pyproject.toml; without it the section checks skip.
"""

import doctest
import enum
import inspect
import subprocess
import sys
import warnings

import pytest

import inflarm_opt

from .reference import ROOT

#: The public face's docstrings are a contract checked like the CLI's behaviour.
pytestmark = pytest.mark.tier3

NAMES = sorted(n for n in inflarm_opt.__all__ if n != "__version__")
FUNCTIONS = [n for n in NAMES if not inspect.isclass(getattr(inflarm_opt, n))]
CLASSES = [n for n in NAMES if inspect.isclass(getattr(inflarm_opt, n))]
SKIPPED_KINDS = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


def _doc(obj):
    """numpydoc's parse of ``obj``'s docstring; a parse warning (an unknown section, a
    malformed one) fails the test. Without numpydoc the section checks are skipped (the
    examples still run)."""
    npd = pytest.importorskip("numpydoc.docscrape")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if inspect.isclass(obj):
            return npd.ClassDoc(obj, config={"show_class_members": False})
        return npd.FunctionDoc(obj)


def _documented(section):
    """Parameter names of a Parameters (or Attributes) section; ``a, b : float`` gives both."""
    return {name.strip().lstrip("*") for p in section for name in p.name.split(",")}


def _signature_names(obj):
    """Parameters a caller may pass: not ``self``, ``*args``/``**kwargs`` or private ``_x``."""
    return {p.name for p in inspect.signature(obj).parameters.values()
            if p.name != "self" and p.kind not in SKIPPED_KINDS and not p.name.startswith("_")}


def test_the_public_face_is_covered():
    assert len(NAMES) == len(inflarm_opt.__all__) - 1
    assert FUNCTIONS and CLASSES


@pytest.mark.parametrize("name", NAMES)
def test_summary_and_examples(name):
    doc = _doc(getattr(inflarm_opt, name))
    summary = " ".join(doc["Summary"]).strip()
    assert summary, f"{name}: no one-line summary"
    assert len(doc["Summary"]) == 1, f"{name}: the summary is more than one line"
    assert any(line.strip().startswith(">>>") for line in doc["Examples"]), \
        f"{name}: no Examples section with a doctest"


@pytest.mark.parametrize("name", FUNCTIONS)
def test_function_parameters_and_returns(name):
    obj = getattr(inflarm_opt, name)
    doc = _doc(obj)
    documented, signature = _documented(doc["Parameters"]), _signature_names(obj)
    assert not signature - documented, f"{name}: undocumented parameters"
    assert not documented - signature, f"{name}: documented but not in the signature"
    for p in doc["Parameters"]:
        assert p.type.strip(), f"{name}: parameter {p.name!r} has no type"
        assert " ".join(p.desc).strip(), f"{name}: parameter {p.name!r} has no description"
    assert doc["Returns"], f"{name}: no Returns section"


@pytest.mark.parametrize("name", CLASSES)
def test_class_fields_documented(name):
    """A class documents what it is made of: its Parameters or Attributes cover every
    constructor argument (an Enum has members, not arguments)."""
    obj = getattr(inflarm_opt, name)
    doc = _doc(obj)
    documented = _documented(doc["Parameters"]) | _documented(doc["Attributes"])
    assert documented, f"{name}: neither a Parameters nor an Attributes section"
    if issubclass(obj, enum.Enum):
        return
    missing = _signature_names(obj) - documented
    assert not missing, f"{name}: constructor arguments not documented: {sorted(missing)}"


@pytest.mark.parametrize("name", NAMES)
def test_examples_run(name, monkeypatch):
    monkeypatch.chdir(ROOT)  # the examples read problems/*.yaml by relative paths
    monkeypatch.setenv("MPLBACKEND", "Agg")
    obj = getattr(inflarm_opt, name)
    tests = [t for t in doctest.DocTestFinder().find(obj, name, globs={}) if t.examples]
    assert tests, f"{name}: no doctest examples found"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"


def test_python_m_prints_the_version():
    proc = subprocess.run([sys.executable, "-m", "inflarm_opt", "--version"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"inflarm-opt {inflarm_opt.__version__}"
