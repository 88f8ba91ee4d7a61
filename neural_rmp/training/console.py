"""One line per Lightning event on the console, and no vendor tips.

Lightning gives its loggers their own stderr handlers when it is imported; Hydra then gives the
root logger a handler too, and a record that reaches both prints twice. With a root handler
present, Lightning's loggers hand their records to it alone; without one, each keeps a single
handler. Records that advertise Lightning's cloud products ("💡 Tip: ...") are dropped.
"""

from __future__ import annotations

import logging

LIGHTNING_LOGGERS = ("lightning", "lightning.pytorch", "lightning.fabric")


class DropVendorTips(logging.Filter):
    """Drops Lightning's product tips."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.getMessage()).lstrip().startswith("💡 Tip")


def _with_filter(handler: logging.Handler) -> None:
    if not any(isinstance(f, DropVendorTips) for f in handler.filters):
        handler.addFilter(DropVendorTips())


def quiet_lightning_logging() -> None:
    """Route Lightning's log records so that each prints once, without tips (idempotent)."""
    root = logging.getLogger()
    for handler in root.handlers:
        _with_filter(handler)
    for name in LIGHTNING_LOGGERS:
        log = logging.getLogger(name)
        if root.handlers:
            for handler in list(log.handlers):
                log.removeHandler(handler)
            log.propagate = True
        else:
            for handler in log.handlers:
                _with_filter(handler)
    if not root.handlers:  # "lightning.pytorch" and "lightning.fabric" print; "lightning" hands up
        parent = logging.getLogger("lightning")
        parent.propagate = False
        for name in LIGHTNING_LOGGERS[1:]:
            logging.getLogger(name).propagate = False
