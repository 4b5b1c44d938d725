# Config validation, paths, helpers and every policy list the stage files share (see docs/architecture.md).
# Stage files read these names and define none of their own lists that another file extends.

import os
import sys

from qcsa.config import ConfigError, validate_config
from qcsa.provenance import code_hash

# Validate the merged config (config.yaml + --configfile + --config) and write
# the typed values back: nested --config values arrive as strings. A bad config
# prints its message alone (no traceback lines) and exits with status 1.
try:
    _validated = validate_config(config)
except ConfigError as error:
    print(error, file=sys.stderr)
    sys.exit(1)
config.clear()
config.update(_validated.model_dump())

DATASET = config["dataset"]
RESULTS = f"results/{DATASET}"
LOGS = f"logs/{DATASET}"
BENCHMARKS = f"{RESULTS}/benchmarks"
PAPER_TABLES = config["paper_tables_dir"]
SEQUENCES = config["sequences"]
TRAINING_SEQUENCES = config["training_sequences"]
DESCRIPTORS = list(config["descriptors"])
SCRIPTS = os.path.join(workflow.basedir, "workflow", "scripts")


wildcard_constraints:
    seq="|".join(SEQUENCES + TRAINING_SEQUENCES),
    descriptor="|".join(DESCRIPTORS),


def code(script):
    """Hash of the qcsa sources a script imports: a param, so code changes rerun its jobs."""
    return code_hash(os.path.join(SCRIPTS, script))


def sequence_dir(seq):
    return f"{RESULTS}/sequences/{seq}"


def horizon_name(horizon):
    """Folder and policy suffix of a horizon [n_min, n_max]: "h5-11"."""
    return f"h{horizon[0]}-{horizon[1]}"


def config_keys(section, *keys):
    """The named keys of one config section: a rule's params carry only what its job reads."""
    return {key: config[section][key] for key in keys}


def qcsa_settings(*keys, horizon=None):
    """The named keys of the qcsa config section, and ``horizon`` in place of the main one if given: a rule's
    params carry only what it reads, so that a delta override reruns admission but not calibration,
    proposals or the gate."""
    settings = {key: config["qcsa"][key] for key in keys}
    return settings if horizon is None else settings | {"horizon": horizon}


# ----------------------------------------------------------------------------- horizons (calibration)

MAIN_HORIZON = horizon_name(config["qcsa"]["horizon"])
# Every horizon the configured policies use: the main one and the sweep's.
HORIZONS = {horizon_name(h): h for h in [config["qcsa"]["horizon"], *config["sweeps"]["horizon"]]}

# ----------------------------------------------------------------------------- admission policies

# Factor policies of Top1+G-ICP and whether they apply the gate's fitness/RMSE decision.
TOP1_FACTOR_POLICIES = {"top1": True, "top1_gate_off": False}
# QCSA proposals per horizon: the representatives of every query whose best segment reaches the boundary
# of the loosest configured delta (main or sweep), so any delta up to it selects among pairs the gate has
# registered already: a delta override within that range reruns no proposal or gate job.
QCSA_PROPOSALS = {name: "qcsa" if name == MAIN_HORIZON else f"qcsa_{name}" for name in HORIZONS}
LOOSEST_DELTA = max([config["qcsa"]["delta"], *config["sweeps"]["delta"]])
# Sparse Top1+G-ICP policies (qcsa.admission.same_budget.SPARSE_TOP1_RULES): they cut Top1's gated factors
# and propose nothing, so they never reach the gate.
SPARSE_TOP1_POLICIES = ["top1_score", "top1_fitness", "top1_run_balanced"]
# Policies whose proposals the gate registers (read by gate.smk); the gate registers only pairs not cached.
PROPOSAL_POLICIES = ["top1", *QCSA_PROPOSALS.values(), "seqslam"]


def qcsa_variant(delta, horizon, gate_on):
    return {"delta": delta, "horizon": horizon, "gate_on": gate_on, "proposals": QCSA_PROPOSALS[horizon]}


# QCSA factor policies: the main operating point with the gate on and off, and the sensitivity sweep
# (one parameter at a time; a sweep value equal to the main one is the main policy).
QCSA_POLICIES = {
    "qcsa": qcsa_variant(config["qcsa"]["delta"], MAIN_HORIZON, True),
    "qcsa_gate_off": qcsa_variant(config["qcsa"]["delta"], MAIN_HORIZON, False),
}
DELTA_SWEEP = {
    delta: "qcsa" if delta == config["qcsa"]["delta"] else f"qcsa_delta{delta:g}" for delta in config["sweeps"]["delta"]
}
HORIZON_SWEEP = {name: QCSA_PROPOSALS[name] for name in map(horizon_name, config["sweeps"]["horizon"])}
QCSA_POLICIES |= {
    policy: qcsa_variant(delta, MAIN_HORIZON, True) for delta, policy in DELTA_SWEEP.items() if policy != "qcsa"
}
QCSA_POLICIES |= {
    policy: qcsa_variant(config["qcsa"]["delta"], name, True)
    for name, policy in HORIZON_SWEEP.items()
    if policy != "qcsa"
}
# LLR ablation stages of Table V (pair-level, before geometry), in stage order (qcsa.admission.llr_tests).
LLR_STAGES = ["llr_vanilla", "llr_hardneg", "llr_pair_quantile"]

# ----------------------------------------------------------------------------- tables

# Policy blocks of Table I, in column order (qcsa.report.lib_sparse.POLICY_BLOCKS names each one).
LIB_SPARSE_POLICIES = ["qcsa", "top1"]
# Rows of Table II, in row order (qcsa.report.icp_dependence.AUDIT_ROWS names each one).
ICP_DEPENDENCE_POLICIES = ["top1_gate_off", "top1", "qcsa_gate_off", "qcsa"]
# Table III rows in order: (param, value label, policy).
SENSITIVITY_ROWS = [("delta", f"{delta:.2f}", policy) for delta, policy in DELTA_SWEEP.items()] + [
    ("horizon", f"[{name[1:].replace('-', ',')}]", policy) for name, policy in HORIZON_SWEEP.items()
]
SENSITIVITY_POLICIES = [policy for _, _, policy in SENSITIVITY_ROWS]
# Rows of Table IV after the odometry-only row, in row order (qcsa.report.same_budget.METHOD_LABELS).
SAME_BUDGET_POLICIES = [*SPARSE_TOP1_POLICIES, "seqslam", "qcsa"]
