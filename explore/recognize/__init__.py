"""Object recognition from touch.

Model-based (seed 000): :mod:`~explore.recognize.models` (object models),
:mod:`~explore.recognize.features` and :mod:`~explore.recognize.touch` (what a touch reports),
:mod:`~explore.recognize.interpret` (sparse features against the models),
:mod:`~explore.recognize.active` (choosing the next touch). Bag-of-words (seed 004):
:mod:`~explore.recognize.tactile_sift` (the descriptor), :mod:`~explore.recognize.bow` (the
dictionary and the classifier), :mod:`~explore.recognize.bow_synthetic` (synthetic frames),
:mod:`~explore.recognize.dataset` (tactile datasets on disk). Import the modules themselves;
this package re-exports nothing.
"""

__all__: list[str] = []
