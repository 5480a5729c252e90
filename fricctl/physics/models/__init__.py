"""The friction models, one module each, and their registry (:mod:`fricctl.physics.models.registry`).

:mod:`~fricctl.physics.models.base` says what a model declares; :mod:`~fricctl.physics.models.params`
declares the shared parameters once. The laws themselves are written over the ``ops`` namespaces of
:mod:`fricctl.physics.ops`.
"""
