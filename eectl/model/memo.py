"""Results remembered per object: a robot's model and each partition are derived once per process."""

from __future__ import annotations

import functools


def per_object(maxsize: int):
    """Remember ``f(obj, *args)`` by the identity of ``obj`` and the (hashable) ``args``.

    For immutable objects that are not hashable (a Dynamics holds a dict of parameter values).
    The entry keeps ``obj`` alive, so that its id is not reused by another object while it stands.
    """

    def decorate(f):
        cache: dict = {}

        @functools.wraps(f)
        def remembered(obj, *args):
            key = (id(obj), *args)
            known = cache.get(key)
            if known is not None and known[0] is obj:
                return known[1]
            value = f(obj, *args)
            if len(cache) >= maxsize:
                cache.clear()
            cache[key] = (obj, value)
            return value

        return remembered

    return decorate
