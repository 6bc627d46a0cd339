"""The stiffness-split analysis: which split a method should use at a step, and why.

``sampling`` (J along a preliminary run) -> ``prediction`` (h_max, h_acc) and ``modes``
(stiff modes, stiff leak) -> ``choice`` (the recommendation, cached; behind ``auto`` and the
default split of ``simulate``) -> ``results`` (what ``symdae analyze`` prints) and ``plots``.
"""
