"""Env families as plug-ins: one folder per family, one registry (``registry``).

``base`` is the contract a family implements; ``registry`` maps a name, an env id, a cost
config type or a recipe/protocol document to its family; ``envs`` makes live envs with the
family's wrappers and the cost model; ``protocols`` reads evaluation protocols. The shipped
families are ``pointmaze``, ``fetchpush``, ``gridworld``, ``mountaincar`` and ``lunarlander``.
"""
