"""layered-depth: photo -> layered-depth stroke plan -> dual-arm robotic drawing.

NumPy in, NumPy out::

    import ldcore

    scene = ldcore.Scene.from_npz("scene.npz")       # or Scene.from_arrays(...)
    plan = ldcore.plan(scene, n=2000, k=4, order="layered", seed=0)
    plan.points, plan.offsets, plan.color, plan.frame  # the strokes as arrays
    image = plan.render(upto=500)                      # (H, W, 3) uint8
    plan.snapshots                                     # {50: ..., 250: ..., ..., N: ...}
    plan.to_mcap("plan.mcap"); plan.to_json("plan.json"); plan.to_svg("plan.svg")
    ldcore.mae(plan.painting, scene.image), ldcore.ssim(plan.painting, scene.image)
    ldcore.eval(plan, scene)["silhouette_first"]["share"]  # order quality (docs/evaluation.md)

    T = ldcore.ur5e.fk(q)                              # (4, 4) root_from_tool0, m
    Q = ldcore.ur5e.ik(T)                              # (M, 6): every IK branch
    q = ldcore.ur5e.ik_nearest(T, q_prev)              # (6,)
    cell = ldcore.Cell.from_toml("cell.toml"); cell.check_reach()

    run = ldcore.schedule(plan, cell)                  # both arms, verified (as `ld-cli run`)
    run.summary["makespan_s"], run.min_separation      # figures of the run
    run.stroke_arm, run.stroke_start_s, run.stroke_end_s
    run.left.times_s, run.left.q                       # (T,), (T, 6) every 0.05 s; run.sample(dt)
    run.to_mcap("run.mcap"); run.urscript("left"); run.program("left")
    ldcore.read_run_programs("run/")                  # the executor's programs ld-cli run wrote
    ldcore.body_distance(left_q, right_q)             # mm between the arms' bodies there

Errors are the classes of :mod:`ldcore.errors` (``LdError`` and its subclasses), also
importable from here. The native module ``ldcore._ldcore`` is loaded on first use of a name
that needs it, so ``ldcore.errors`` and ``ldcore.sync`` work without it.

The perception sidecar ``ldcore.perception`` (photo -> scene.npz) is a separate, pure-Python
distribution (``ldcore-perception``, in py/perception) that ships only the folder
``ldcore/perception/``; ``ldcore`` imports it only inside ``ldcore.face`` (the face detector
of ``ldcore.eval``'s face onset), and works without it.
"""

from __future__ import annotations

from pkgutil import extend_path as _extend_path
from typing import TYPE_CHECKING, Any

from . import errors as _errors
from .errors import CellError as CellError
from .errors import CheckFailed as CheckFailed
from .errors import ControllerError as ControllerError
from .errors import Disconnected as Disconnected
from .errors import InvalidParameterError as InvalidParameterError
from .errors import KinematicsError as KinematicsError
from .errors import KinematicsInputError as KinematicsInputError
from .errors import LdError as LdError
from .errors import LdIOError as LdIOError
from .errors import PlanError as PlanError
from .errors import ProtectiveStop as ProtectiveStop
from .errors import RunFolderError as RunFolderError
from .errors import RunnerError as RunnerError
from .errors import SceneError as SceneError
from .errors import ScheduleError as ScheduleError
from .errors import ScheduleParameterError as ScheduleParameterError
from .errors import SingularError as SingularError
from .errors import UnreachableError as UnreachableError

if TYPE_CHECKING:
    from ._ldcore import COLOR_SPACES as COLOR_SPACES
    from ._ldcore import ORDERS as ORDERS
    from ._ldcore import PLAN_VERSION as PLAN_VERSION
    from ._ldcore import SCENE_KEYS as SCENE_KEYS
    from ._ldcore import SCENE_VERSION as SCENE_VERSION
    from ._ldcore import ArmTimeline as ArmTimeline
    from ._ldcore import Cell as Cell
    from ._ldcore import CellLog as CellLog
    from ._ldcore import JointLimits as JointLimits
    from ._ldcore import Plan as Plan
    from ._ldcore import Robot as Robot
    from ._ldcore import Scene as Scene
    from ._ldcore import Schedule as Schedule
    from ._ldcore import body_distance as body_distance
    from ._ldcore import default_params as default_params
    from ._ldcore import default_schedule_params as default_schedule_params
    from ._ldcore import eval as eval
    from ._ldcore import mae as mae
    from ._ldcore import plan as plan
    from ._ldcore import read_run_programs as read_run_programs
    from ._ldcore import schedule as schedule
    from ._ldcore import ssim as ssim
    from ._ldcore import ur5e as ur5e
    from ._ldcore import urscript_resume as urscript_resume

# ldcore.perception lives in its own distribution. Installed into the same site-packages it is
# an ordinary subpackage; anywhere else on sys.path (an editable install's .pth entry, another
# prefix, PYTHONPATH) this adds its ldcore/ folder to the package's search path.
__path__ = _extend_path(__path__, __name__)

__version__ = "0.1.0"

# Names served by the native module, loaded lazily by __getattr__.
_NATIVE = (
    "COLOR_SPACES",
    "ORDERS",
    "PLAN_VERSION",
    "SCENE_KEYS",
    "SCENE_VERSION",
    "ArmTimeline",
    "Cell",
    "CellLog",
    "JointLimits",
    "Plan",
    "Robot",
    "Scene",
    "Schedule",
    "body_distance",
    "default_params",
    "default_schedule_params",
    "eval",
    "mae",
    "plan",
    "read_run_programs",
    "schedule",
    "ssim",
    "ur5e",
    "urscript_resume",
)

__all__ = [*_NATIVE, *_errors.__all__, "__version__"]


def __getattr__(name: str) -> Any:
    if name in _NATIVE:
        try:
            from . import _ldcore
        except ImportError as e:
            raise ImportError(
                f"ldcore.{name} needs the native module ldcore._ldcore, which is not built: "
                "install the package (`pip install ./py`) or, in a checkout, `make native` "
                "(`maturin develop --release -m py/Cargo.toml`)"
            ) from e
        value = getattr(_ldcore, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ldcore' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_NATIVE))
