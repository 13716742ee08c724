"""stylecomp: style components for motion capture (Shapiro, Cao and Faloutsos, GI 2006).

Layers, imports pointing one way: ``core`` (numpy, scipy, scikit-learn), ``io`` (file
formats, on core), ``render`` (moderngl, no Qt) and ``app`` (Qt widgets).
"""

__version__ = "0.1.0"
