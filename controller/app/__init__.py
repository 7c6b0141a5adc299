"""The wiregrasp application: the ``wiregrasp`` command and what it runs (generate, train,
evaluate, detect, bench, reproduce, grasp episodes, campaign, demo, videos).

It is built on the library (``sim``, ``detector`` and the control core in ``controller``); the
library never imports it.
"""
