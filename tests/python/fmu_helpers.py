"""A thin driver of one FMU instance through fmpy's low-level FMU2Slave, with the log
messages collected."""
import ctypes

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
)

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


class Driver:
    def __init__(self, md, unzipped, name="inst", logging=False):
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.messages = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE()
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE()
        self.callbacks = cb
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=cb, loggingOn=logging)
        self.t = 0.0

    def raw(self, fname, restype=ctypes.c_int):
        """The C function itself (returns the status instead of raising); pass ctypes
        arguments."""
        return raw(self.fmu, fname, restype)

    def set(self, **values):
        for name, x in values.items():
            t = self.types[name]
            if t == "Real":
                self.fmu.setReal([self.vr[name]], [x])
            elif t in ("Integer", "Enumeration"):
                self.fmu.setInteger([self.vr[name]], [int(x)])
            else:
                self.fmu.setBoolean([self.vr[name]], [bool(x)])

    def get(self, *names):
        out = []
        for name in names:
            t = self.types[name]
            if t == "Real":
                out.append(self.fmu.getReal([self.vr[name]])[0])
            elif t in ("Integer", "Enumeration"):
                out.append(self.fmu.getInteger([self.vr[name]])[0])
            else:
                out.append(bool(self.fmu.getBoolean([self.vr[name]])[0]))
        return out

    def init(self, **params):
        self.fmu.setupExperiment(startTime=0.0)
        self.set(**params)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def step(self, h, n=1):
        for _ in range(n):
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t += h

    def outputs(self):
        names = [v.name for v in self.md.modelVariables if v.causality == "output"]
        return dict(zip(names, self.get(*names)))

    def errors(self):
        return [m for s, c, m in self.messages if s == ERROR]

    def close(self):
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()


def raw(fmu, fname, restype=ctypes.c_int):
    # a handle of our own, so that fmpy's prototypes of the same functions stay untouched
    f = getattr(ctypes.CDLL(fmu.dll._name), fname)
    f.restype = restype
    f.argtypes = None
    return f


def status_of(call):
    """Run an fmpy call; its status (0 when it did not raise)."""
    try:
        call()
        return OK
    except FMICallException as e:
        return e.status
