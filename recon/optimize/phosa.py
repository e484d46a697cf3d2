"""Old import names of PHOSA's joint stage: it is ``recon.optimize.joint`` (one stage for
every method; PHOSA's is its configuration in ``conf/method/phosa.yaml``)."""

from recon.optimize.joint import JointStageSettings as PhosaJointSettings
from recon.optimize.joint import optimise_joint
from recon.optimize.joint_loss import depth_pair_weights

__all__ = ["PhosaJointSettings", "depth_pair_weights", "optimise_phosa"]


def optimise_phosa(people, objects, camera, settings, callback=None):
    """``optimise_joint`` without penetration grids (PHOSA computes no collision)."""
    return optimise_joint(people, objects, [None] * len(people), [None] * len(objects),
                          camera, settings, callback)
