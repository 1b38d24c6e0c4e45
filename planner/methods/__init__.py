"""Planning methods: one module per method, found by the registry.

>>> from planner.methods import get_method, method_names
>>> method_names()
('pseudoinverse', 'udmp-closed-form', 'udmp-nlp')
>>> get_method("udmp-nlp").description
'multiple-shooting NLP (IPOPT), dynamically feasible by construction'

See :mod:`planner.methods.base` for what a method is and
:mod:`planner.methods.registry` for how a new one is found.
"""

from planner.methods.registry import METHODS, get_method, method_names

__all__ = ["METHODS", "get_method", "method_names"]
