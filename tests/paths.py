"""Where the tests find things: the project, the bundled samples, the real motion capture.

The real motion-capture clips live outside the project, in ``../shared/mocap`` beside the
project root (their licences keep them out of the repository); the project's own generated
clips are in ``data/samples``. Both are found from this file, never from the working
directory. Tests import these names (``tests/`` is on pytest's ``pythonpath``).
"""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parent
PROJECT = TESTS.parent
MOCAP_DIR = PROJECT.parent / "shared" / "mocap"
SAMPLE_DIR = PROJECT / "data" / "samples"
