"""IK requests as the REST API and the batch jobs run them (the contract is in
:mod:`app.schemas.ik`; its conversions in :mod:`app.schemas.ik_results`).

Modules:
    checks: checks only the robot can judge (initial tendons in bounds, one target kind).
    single: one ``/ik`` request solved, request model in, response model out.
    trajectories: a trajectory's chunks solved and joined, a whole request solved.
"""
