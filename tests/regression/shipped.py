"""Fingerprints of every shipped scenario's run, for the regression test of the staged engine.

``python tests/regression/shipped.py SRC OUT.json`` runs the scenarios with the etsmc found in
``SRC`` (a source tree: ``src`` of a checkout) and writes, per scenario, the integral of ``|E|``,
the final error, the largest command and the event count; the test compares today's engine with
the values the engine before the stages (commit 034ab8e) wrote.
"""

import json
import sys
import warnings

import numpy as np

SCENARIOS = ("exp1_case1", "exp1_case2", "exp2_nath", "exp2_proposed_et", "mc_exp1_robustness")


def fingerprint(res) -> dict:
    dt = float(res.t[1] - res.t[0])
    return {"steps": len(res.t), "iae": (np.sum(np.abs(res.E), axis=0) * dt).tolist(),
            "final_E": res.E[-1].tolist(), "max_V": np.max(np.abs(res.V), axis=0).tolist(),
            "events": int(np.sum(res.event)), "status": res.status}


def main(src: str, out: str) -> None:
    sys.path.insert(0, src)
    import etsmc

    warnings.simplefilter("ignore")
    data = {name: fingerprint(etsmc.simulate(etsmc.load_scenario(name))) for name in SCENARIOS}
    with open(out, "w") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
