"""The layout (issue 13 item 5): the planner a user imports stands on its own; its references (LP,
ruckig, random cases, benchmark) and the thesis' other approaches are sub-packages it never imports."""
import subprocess
import sys

IMPORT_EVERY_PLANNER_MODULE = """
import importlib, pkgutil, sys
import planner
for module in pkgutil.iter_modules(planner.__path__):
    if not module.ispkg:
        importlib.import_module("planner." + module.name)
print(sorted(name for name in sys.modules if name.startswith(("planner.references", "planner.approaches"))))
"""


def test_no_planner_module_imports_the_references_or_the_other_approaches():
    """In a fresh interpreter every module at planner/'s top level is imported; a reference or an
    approach loaded along with them (an import of ruckig_reference in search.py, say) fails."""
    done = subprocess.run([sys.executable, "-c", IMPORT_EVERY_PLANNER_MODULE], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
