"""The preamble of a benchmark's child process that imports another tremor-rig tree.

A benchmark that measures two source trees side by side runs each in a child process
(``python -c PREAMBLE + code``) with the tree's folder in the environment variable
``TREMOR_RIG_SOURCE``. The preamble puts that folder first on ``sys.path``, past the
editable install's finder (which would import the installed tree's ``rig``), and, where
the folder has ``plugins/`` but no ``rig_plugins`` (a plain checkout or ``git archive``
of one), imports ``plugins/`` under the name the plug-ins are installed and loaded by.
Without the variable it does nothing.
"""

PREAMBLE = r"""
import os, sys
if os.environ.get("TREMOR_RIG_SOURCE"):  # another tree: past the editable install's finder
    _tree = os.environ["TREMOR_RIG_SOURCE"]
    sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f)]
    sys.path.insert(0, _tree)
    _plugins = os.path.join(_tree, "plugins")
    if (not os.path.exists(os.path.join(_tree, "rig_plugins"))
            and os.path.isfile(os.path.join(_plugins, "__init__.py"))):
        import importlib.util
        _spec = importlib.util.spec_from_file_location(
            "rig_plugins", os.path.join(_plugins, "__init__.py"),
            submodule_search_locations=[_plugins])
        _module = importlib.util.module_from_spec(_spec)
        sys.modules["rig_plugins"] = _module
        _spec.loader.exec_module(_module)
"""
