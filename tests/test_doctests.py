"""The examples in kr5lib's docstrings are run: an example that no longer holds fails here."""
import doctest
import importlib
import pkgutil

import pytest

import kr5lib

MODULES = sorted(m.name for m in pkgutil.walk_packages(kr5lib.__path__, "kr5lib.")
                 if not m.name.endswith("__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {name} failed"
