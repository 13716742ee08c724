"""Run the real editor with a test's script inside it: ``python tests/editor_launcher.py SCRIPT [FILE...]``.

The editor starts exactly as ``stylecomp gui [FILE...]`` does (:func:`stylecomp.app.run_editor`);
once its window is up, SCRIPT runs with ``window`` (the
:class:`~stylecomp.app.main_window.MainWindow`) in its namespace, so a test drives a real editor
process and can kill it (``tests/app/test_app_recovery.py``). A script that raises ends the editor
with status 3 and its traceback on stderr. This hook lives with the tests, not in the
released package.
"""

from __future__ import annotations

import runpy
import sys

from paths import PROJECT

ROOT = PROJECT


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))  # this checkout's stylecomp
    from stylecomp.app import run_editor

    script, files = argv[0], argv[1:]

    def ready(window) -> None:
        runpy.run_path(script, init_globals={"window": window}, run_name="__stylecomp_test__")

    return run_editor(files, ready=ready)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
