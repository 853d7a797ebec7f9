# Why a 2 cm forward pelvis CoM error makes the 21 N s push fall (model_errors_21Ns.yaml,
# case 3): the weight transfer waits for the *estimated* ICP within transfer_tolerance (1 cm)
# of the stance foot's centroid, which the nominal model's estimate, off by the CoM error,
# never reaches; the push then lands in transfer, where the state machine does not step.
# A looser tolerance lets the transfer finish and tests that reading.
name: pelvis_com_transfer
base: ../diagrams/balance_push.yaml
settle: 2.0
grid:
  robot.model_error.pelvis_com_shift: [[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0]]
  controller.balance.transfer_tolerance: [0.01, 0.025]
