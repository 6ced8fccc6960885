"""A small ctypes layer over the Open Dynamics Engine's C library (``libode``), for ``ode_backend``.

Only the functions the ODE replay calls are declared, each with its prototype made once:
world, bodies (kinematic ones too), boxes and a plane, slider joints, contact joints, ``dCollide``,
the random seed and the message handlers.  Why a layer of its own rather than a general binding:

* it asks the library whether it is built in double precision (``dCheckConfiguration``) and refuses
  a single-precision build, whose structs every call would read wrongly;
* ``dCollide`` fills an array of ``dContact`` (its stride is the struct's size), which the layer
  passes as raw addresses;
* ODE's message functions take a ``va_list``: the handlers here format it with the C library's
  ``vsnprintf``, so an LCP warning is counted (``Messages``), never printed, and a fatal error's
  text reaches ``isolate.report_fatal`` before ODE ends the process (``dError`` calls ``exit(1)``,
  ``dDebug`` calls ``abort()``: no handler can return to Python).

The library is found by ``ctypes.util.find_library("ode")`` (Debian: ``libode8``, found through the
ldconfig cache without the -dev package; macOS: Homebrew's ``ode``), then by its usual file names.
``load()`` raises ``MissingSimDependency`` with the one-line fix when there is none.

The struct layouts are ODE 0.13-0.16's ``include/ode/contact.h`` and ``mass.h`` (``dReal`` double,
``dVector3`` four of them, ``dMatrix3`` twelve); ``test_ode.py`` checks that ``dCollide`` fills them.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from ctypes import CFUNCTYPE, POINTER, Structure, c_char_p, c_double, c_int, c_uint, c_ulong, c_void_p
from dataclasses import dataclass, field
from typing import Any

from . import isolate
from .scene import MissingSimDependency

__all__ = [
    "ODE_HINT",
    "Messages",
    "dContact",
    "dMass",
    "load",
]

ODE_HINT = ("the ODE replay needs the ODE library (libode 0.16, double precision): "
            "apt-get install libode8 (Debian/Ubuntu) or brew install ode (macOS)")

dReal = c_double
dVector3 = dReal * 4
dMatrix3 = dReal * 12

# Contact surface modes (contact.h) and joint parameters (common.h).
CONTACT_BOUNCE = 0x004
CONTACT_SOFT_ERP = 0x008
CONTACT_SOFT_CFM = 0x010
CONTACT_APPROX1 = 0x7000  #: the friction pyramid for both directions (and the normal)
PARAM_LO_STOP, PARAM_HI_STOP, PARAM_VEL, PARAM_FMAX, PARAM_FUDGE = 0, 1, 2, 5, 6
PARAM_CFM, PARAM_STOP_ERP, PARAM_STOP_CFM = 8, 9, 10


class dSurfaceParameters(Structure):
    _fields_ = [("mode", c_int), ("mu", dReal), ("mu2", dReal), ("rho", dReal), ("rho2", dReal),
                ("rhoN", dReal), ("bounce", dReal), ("bounce_vel", dReal), ("soft_erp", dReal),
                ("soft_cfm", dReal), ("motion1", dReal), ("motion2", dReal), ("motionN", dReal),
                ("slip1", dReal), ("slip2", dReal)]


class dContactGeom(Structure):
    _fields_ = [("pos", dVector3), ("normal", dVector3), ("depth", dReal), ("g1", c_void_p),
                ("g2", c_void_p), ("side1", c_int), ("side2", c_int)]


class dContact(Structure):
    _fields_ = [("surface", dSurfaceParameters), ("geom", dContactGeom), ("fdir1", dVector3)]


class dMass(Structure):
    _fields_ = [("mass", dReal), ("c", dVector3), ("I", dMatrix3)]


#: void dMessageFunction(int errnum, const char *msg, va_list ap): a va_list is passed as a pointer
#: on x86-64 and AArch64 (an array type there, a by-reference struct here).
MESSAGE_FUNCTION = CFUNCTYPE(None, c_int, c_char_p, c_void_p)

_P, _R, _I, _U = c_void_p, dReal, c_int, c_uint
#: name -> (restype, argtypes)
_PROTOTYPES: dict[str, tuple[Any, tuple[Any, ...]]] = {
    "dInitODE2": (_I, (_U,)),
    "dCheckConfiguration": (_I, (c_char_p,)),
    "dSetErrorHandler": (None, (MESSAGE_FUNCTION,)),
    "dSetDebugHandler": (None, (MESSAGE_FUNCTION,)),
    "dSetMessageHandler": (None, (MESSAGE_FUNCTION,)),
    "dError": (None, (_I, c_char_p)),
    "dDebug": (None, (_I, c_char_p)),
    "dRandSetSeed": (None, (c_ulong,)),
    "dRandGetSeed": (c_ulong, ()),
    "dWorldCreate": (_P, ()),
    "dWorldDestroy": (None, (_P,)),
    "dWorldSetGravity": (None, (_P, _R, _R, _R)),
    "dWorldSetERP": (None, (_P, _R)),
    "dWorldSetCFM": (None, (_P, _R)),
    "dWorldSetQuickStepNumIterations": (None, (_P, _I)),
    "dWorldSetContactSurfaceLayer": (None, (_P, _R)),
    "dWorldSetMaxAngularSpeed": (None, (_P, _R)),
    "dWorldSetAutoDisableFlag": (None, (_P, _I)),
    "dWorldSetAutoDisableAverageSamplesCount": (None, (_P, _U)),
    "dWorldQuickStep": (_I, (_P, _R)),
    "dWorldStep": (_I, (_P, _R)),
    "dBodyCreate": (_P, (_P,)),
    "dBodyDestroy": (None, (_P,)),
    "dBodySetKinematic": (None, (_P,)),
    "dBodySetMass": (None, (_P, POINTER(dMass))),
    "dBodySetPosition": (None, (_P, _R, _R, _R)),
    "dBodySetRotation": (None, (_P, POINTER(dMatrix3))),
    "dBodySetLinearVel": (None, (_P, _R, _R, _R)),
    "dBodySetAngularVel": (None, (_P, _R, _R, _R)),
    "dBodyGetPosition": (POINTER(dReal), (_P,)),
    "dBodyGetRotation": (POINTER(dReal), (_P,)),
    "dBodyGetLinearVel": (POINTER(dReal), (_P,)),
    "dBodyGetAngularVel": (POINTER(dReal), (_P,)),
    "dMassSetBoxTotal": (None, (POINTER(dMass), _R, _R, _R, _R)),
    "dCreatePlane": (_P, (_P, _R, _R, _R, _R)),
    "dCreateBox": (_P, (_P, _R, _R, _R)),
    "dGeomDestroy": (None, (_P,)),
    "dGeomSetBody": (None, (_P, _P)),
    "dGeomSetOffsetPosition": (None, (_P, _R, _R, _R)),
    "dGeomGetPosition": (POINTER(dReal), (_P,)),
    "dGeomGetRotation": (POINTER(dReal), (_P,)),
    "dCollide": (_I, (_P, _P, _I, _P, _I)),
    "dJointGroupCreate": (_P, (_I,)),
    "dJointGroupDestroy": (None, (_P,)),
    "dJointGroupEmpty": (None, (_P,)),
    "dJointCreateContact": (_P, (_P, _P, _P)),
    "dJointCreateSlider": (_P, (_P, _P)),
    "dJointDestroy": (None, (_P,)),
    "dJointAttach": (None, (_P, _P, _P)),
    "dJointSetSliderAxis": (None, (_P, _R, _R, _R)),
    "dJointSetSliderParam": (None, (_P, _I, _R)),
    "dJointGetSliderPosition": (_R, (_P,)),
    "dJointGetSliderPositionRate": (_R, (_P,)),
}


@dataclass
class Messages:
    """ODE's non-fatal messages (``dMessage``: e.g. "LCP internal error, s <= 0"), counted, not printed."""

    count: int = 0  #: messages since the counter was made
    last: str = ""  #: the most recent one
    by_text: dict[str, int] = field(default_factory=dict)  #: text -> how often

    def add(self, text: str) -> None:
        self.count += 1
        self.last = text
        self.by_text[text] = self.by_text.get(text, 0) + 1


class Library:
    """The loaded ``libode`` with its functions as attributes (``lib.dWorldCreate()``)."""

    def __init__(self, cdll: ctypes.CDLL) -> None:
        self.cdll = cdll
        for name, (restype, argtypes) in _PROTOTYPES.items():
            fn = getattr(cdll, name)
            fn.restype, fn.argtypes = restype, list(argtypes)
            setattr(self, name, fn)
        self.messages = Messages()  #: the process's message counter (a scene resets it, see ``ode_backend``)
        self._vsnprintf = _vsnprintf()
        # Keep the callbacks alive as long as the library: ODE holds only their addresses.
        self._handlers = (MESSAGE_FUNCTION(self._on_message), MESSAGE_FUNCTION(self._on_fatal("ODE error")),
                          MESSAGE_FUNCTION(self._on_fatal("ODE internal error")))
        self.dSetMessageHandler(self._handlers[0])
        self.dSetErrorHandler(self._handlers[1])
        self.dSetDebugHandler(self._handlers[2])

    def _format(self, num: int, msg: bytes | None, ap: int | None) -> str:
        text = (msg or b"").decode("utf-8", "replace")
        if self._vsnprintf is not None and msg is not None and ap is not None:
            buf = ctypes.create_string_buffer(512)
            if self._vsnprintf(buf, len(buf), msg, ap) >= 0:
                text = buf.value.decode("utf-8", "replace")
        return f"{text.strip()} (ODE message {num})"

    def _on_message(self, num: int, msg: bytes | None, ap: int | None) -> None:
        self.messages.add(self._format(num, msg, ap))

    def _on_fatal(self, kind: str) -> Any:
        def handler(num: int, msg: bytes | None, ap: int | None) -> None:
            # ODE ends the process when this returns: say why first (to the parent, in a child).
            isolate.report_fatal(f"{kind}: {self._format(num, msg, ap)}")

        return handler


def _vsnprintf() -> Any:
    """The C library's ``vsnprintf`` (None where there is none to find)."""
    name = ctypes.util.find_library("c") or ("msvcrt" if sys.platform == "win32" else None)
    try:
        libc = ctypes.CDLL(name)
        fn = libc.vsnprintf
    except (OSError, AttributeError, TypeError):
        return None
    fn.restype, fn.argtypes = c_int, [c_char_p, ctypes.c_size_t, c_char_p, c_void_p]
    return fn


_LIBRARY: Library | None = None
_CANDIDATES = ("libode.so.8", "libode.so", "libode.8.dylib", "libode.dylib", "/opt/homebrew/lib/libode.dylib",
               "/usr/local/lib/libode.dylib", "ode.dll", "libode_double.dll")


def load() -> Library:
    """The ODE library, loaded and initialised once per process; ``MissingSimDependency`` if absent.

    Raises ``MissingSimDependency`` (``ODE_HINT``) when no ``libode`` loads, and when the one that
    loads is not built in double precision.
    """
    global _LIBRARY
    if _LIBRARY is not None:
        return _LIBRARY
    names = [n for n in (ctypes.util.find_library("ode"), *_CANDIDATES) if n]
    cdll = None
    for name in names:
        try:
            cdll = ctypes.CDLL(name)
            break
        except OSError:
            continue
    if cdll is None:
        raise MissingSimDependency(ODE_HINT)
    try:
        lib = Library(cdll)
    except AttributeError as exc:  # a library named libode that lacks ODE's functions
        raise MissingSimDependency(f"{ODE_HINT} (the library found has no {exc})") from exc
    lib.dInitODE2(0)
    if not lib.dCheckConfiguration(b"ODE_double_precision"):
        raise MissingSimDependency(f"{ODE_HINT}: the libode found is built in single precision")
    _LIBRARY = lib
    return lib


def as_array(pointer: Any, n: int) -> Any:
    """A numpy view of ``n`` dReals at a pointer ODE returned (valid while the object lives)."""
    import numpy as np

    return np.ctypeslib.as_array(pointer, shape=(n,))
