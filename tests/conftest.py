"""Fixtures shared by the suite, and the check that every test has exactly one tier.

Reference numbers, tolerances, paths and factories live in tests/reference.py.

Tiers (registered in pyproject.toml): a module's ``pytestmark`` gives its dominant tier; a mark
on a test function (or on one ``pytest.param``) overrides it for that test. The nearest level
wins, so ``-m tier1`` selects exactly the tests whose tier is tier1.
"""

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

TIERS = ("tier1", "tier2", "tier3", "bad_input")
#: Modules exempt from the check (none: every test carries its tier).
UNCHECKED_MODULES = ()


@pytest.fixture
def robot():
    from inflarm_opt.model.robot import prototype

    return prototype()


@pytest.fixture
def rng():
    return np.random.default_rng(20210311)


def _nearest_tiers(item):
    """The distinct tier marks of the nearest node (test, class, module) that has any."""
    for node in reversed(item.listchain()):
        names = sorted({m.name for m in node.own_markers if m.name in TIERS})
        if names:
            return names
    return []


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Resolve each test's tier (nearest mark wins) and refuse a test with none or with two
    on the same level. Runs before ``-m`` deselects, so ``-m`` sees the resolved tier."""
    problems, resolved = [], {}
    for item in items:
        names = _nearest_tiers(item)
        exempt = item.path.name in UNCHECKED_MODULES
        if len(names) == 1:
            resolved[item] = names[0]
        elif not exempt:
            why = " and ".join(names) + " on the same level" if names else "no tier mark"
            problems.append(f"  {item.nodeid}: {why}")
    if problems:
        raise pytest.UsageError(
            "every test must carry exactly one of " + ", ".join(TIERS) + " (the module's "
            "pytestmark, or a mark on the test or its pytest.param to override it):\n"
            + "\n".join(problems))
    # move the resolved tier onto the test itself: no inherited second tier is left for -m
    for item in resolved:
        for node in item.listchain():
            node.own_markers[:] = [m for m in node.own_markers if m.name not in TIERS]
    for item, tier in resolved.items():
        item.add_marker(tier)
