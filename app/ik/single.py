"""One IK request solved: the request model in, the response model out."""

from __future__ import annotations

from app.schemas.ik import IKRequest, IKResponse
from core import IKOptions, Robot, solve_ik

_DEFAULT_OPTIONS = IKOptions()


def solve_request(robot: Robot, request: IKRequest) -> IKResponse:
    """``request`` solved for ``robot``.

    Raises:
        InvalidInput: the initial tendons do not fit ``robot`` (``field`` "initial_tendons"),
            or input only the solver can judge.
    """
    initial = None
    if request.initial_tendons is not None:
        initial = robot.check_tendons(request.initial_tendons, name="initial_tendons")
    options = request.options.to_core() if request.options is not None else _DEFAULT_OPTIONS
    solution = solve_ik(
        robot, request.target.to_core(), method=request.method, initial=initial, options=options
    )
    return IKResponse.from_solution(solution)
