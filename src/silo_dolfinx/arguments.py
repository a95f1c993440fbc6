"""What argparse gets wrong on its own: negative numbers in e-notation, an option given twice.

argparse takes ``--zeta -1e7`` for two options (its negative-number pattern has no exponent),
and keeps the last of ``--zeta 1e7 --zeta 1e8`` without a word. :func:`join_negative_numbers`
rewrites the first into ``--zeta=-1e7`` (so the value reaches its range check), and the parsers
of :func:`silo_dolfinx.cli.parser` store every value with :class:`StoreOnce`, which refuses a
second, different value of the same option.
"""

from __future__ import annotations

import argparse
import re

#: A negative number as a user types it: -3, -0.5, -.5, -1e7, -2.5E-3, -inf.
NEGATIVE = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$", re.I)


def join_negative_numbers(argv: list[str]) -> list[str]:
    """``["--zeta", "-1e7"]`` -> ``["--zeta=-1e7"]``: a long option, then a negative number."""
    out: list[str] = []
    for token in argv:
        previous = out[-1] if out else ""
        if NEGATIVE.match(token) and previous.startswith("--") and "=" not in previous:
            out[-1] = f"{previous}={token}"
        else:
            out.append(token)
    return out


class StoreOnce(argparse._StoreAction):
    """``store``, refusing the same option a second time with another value (a usage error)."""

    def __call__(self, parser, namespace, values, option_string=None):
        """Store ``values``; a different earlier value of this option is a usage error."""
        given = getattr(namespace, "_given_once", None)
        if given is None:
            given = {}
            setattr(namespace, "_given_once", given)
        if self.dest in given and given[self.dest] != values:
            parser.error(
                f"{option_string} given twice with different values "
                f"({given[self.dest]!r} and {values!r}): give it once"
            )
        given[self.dest] = values
        super().__call__(parser, namespace, values, option_string)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose options store once (:class:`StoreOnce`); its subparsers too."""

    def __init__(self, *args, **kwargs):
        """As :class:`argparse.ArgumentParser`, with :class:`StoreOnce` as the default action."""
        super().__init__(*args, **kwargs)
        self.register("action", None, StoreOnce)
        self.register("action", "store", StoreOnce)

    def parse_args(self, args=None, namespace=None):
        """Parse, then drop the record of given options from the namespace."""
        ns = super().parse_args(args, namespace)
        if hasattr(ns, "_given_once"):
            delattr(ns, "_given_once")
        return ns
