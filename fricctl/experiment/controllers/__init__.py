"""The controllers as declared objects: one module per ``controller.kind`` and the registry
(:mod:`fricctl.experiment.controllers.registry`; docs/architecture.md § How to add a controller)."""
