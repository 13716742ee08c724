"""Retargeting: a clip on one skeleton put onto another (issue 13).

Engine layer: numpy and scipy only, no Qt. The modules are imported on their own, so that
``stylecomp info`` (which needs only :mod:`stylecomp.retarget.up`) loads no scipy:

``names``
    joint names normalised: namespace, prefix, case, separators, side markers, synonyms.
``up``
    the up axis found from the body.
``body``
    the body parts of a skeleton, from the hierarchy's shape and the clip's poses.
``mapping``
    the automatic joint map with a confidence per joint, and its JSON file.
``solve``
    the retargeting itself, and the joint-direction error of a retargeted clip.

docs/retargeting.md describes the method.
"""
