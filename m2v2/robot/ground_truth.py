"""The experimenter's ground truth: the plant's true state, CoM and CoM velocity, in the same
layout as the state estimator's outputs (so truth and estimate are logged and compared alike)."""

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem


class GroundTruthObserver(LeafSystem):
    """The same outputs as StateEstimator, from the plant's true state: for logging truth and,
    behind the scenario's explicit `use_ground_truth_state` debug switch, for the controller.

    Input `plant_state` ([q; v]); outputs `estimated_state`, `com` (3, m), `com_velocity` (3, m/s).
    Direct feedthrough: evaluate it only from sampled (discrete) consumers.
    """

    def __init__(self, plant: MultibodyPlant):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        n = plant.num_multibody_states()
        self._state = self.DeclareVectorInputPort("plant_state", n)
        only = {self._state.ticket()}   # the input alone, not every source
        self.DeclareVectorOutputPort("estimated_state", n,
                                     lambda c, o: o.SetFromVector(self._state.Eval(c)), only)
        self.DeclareVectorOutputPort("com", 3, self._calc_com, only)
        self.DeclareVectorOutputPort("com_velocity", 3, self._calc_com_velocity, only)

    def _set(self, context):
        self._plant.SetPositionsAndVelocities(self._context, self._state.Eval(context))

    def _calc_com(self, context, output: BasicVector):
        self._set(context)
        output.SetFromVector(self._plant.CalcCenterOfMassPositionInWorld(self._context))

    def _calc_com_velocity(self, context, output: BasicVector):
        self._set(context)
        output.SetFromVector(self._plant.CalcCenterOfMassTranslationalVelocityInWorld(self._context))
