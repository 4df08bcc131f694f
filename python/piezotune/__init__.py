"""piezotune: identify a piezo actuator, simulate, tune and verify its closed loop.

The library's own C++ code behind a Python face (docs/python.md):

    import piezotune as pt
    model = pt.Model.read("data/paper_model.json")
    gains = pt.GainTable.read("data/paper_table2.json")
    trace, result = pt.simulate(model, gains, "1Hz")          # numpy arrays, metrics dict
    runs = pt.batch(model, gains, "1Hz", plants={"a": a_values})  # metrics as arrays

Bad input raises piezotune.InputError (a ValueError) with the message the command
line prints.
"""
__license__ = "Apache-2.0"  # LICENSE, beside this file when installed
from ._piezotune import (InputError, Model, GainTable, Spec, Identification, TuneOutcome,
                         VerifyOutcome, simulate, batch, identify, tune, verify, __version__)

__all__ = ["InputError", "Model", "GainTable", "Spec", "Identification", "TuneOutcome",
           "VerifyOutcome", "simulate", "batch", "identify", "tune", "verify", "__version__",
           "__license__"]
