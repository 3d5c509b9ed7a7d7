"""Learning components of hrc_sim: ST-GCN beta-VAE, recurrent Q-learning, supervised baselines.

Imports torch, numpy and gymnasium spaces only (nothing else of ``hrc_sim``), so the learners can
be reused with any environment that yields (3, N, J) skeleton windows and a behavior-tree state
vector. Modules: ``graph`` and ``stgcn`` (the skeleton graph, the ST-GCN beta-VAE of eq. 1),
``aux_vae`` (with an activity classifier, Fig. 5), ``qnet``, ``replay`` and ``drqn`` (eq. 2, the
episode replay, the agent), ``supervised`` (the baselines), ``end_to_end`` (a downstream loss
fine-tunes the encoder), ``training`` (the loops); ``checkpoint``, ``errors``, ``sequences``.
"""

from hrc_sim.agents.aux_vae import AuxBetaVAE, load_vae
from hrc_sim.agents.checkpoint import load_checkpoint, save_checkpoint
from hrc_sim.agents.drqn import WAIT, DRQNAgent, DRQNConfig, EpsilonSchedule
from hrc_sim.agents.end_to_end import EncoderTuner, end_to_end_update
from hrc_sim.agents.errors import AgentsError, CheckpointError, GraphError, ShapeError
from hrc_sim.agents.graph import spatial_adjacency
from hrc_sim.agents.qnet import RecurrentQNet, dqn_targets, sequence_td_loss
from hrc_sim.agents.replay import EpisodeBatch, EpisodeReplay, make_observations
from hrc_sim.agents.stgcn import (
    BetaVAE,
    STGCNBlock,
    VAEConfig,
    count_parameters,
    window_from_frames,
)
from hrc_sim.agents.supervised import (
    ClassifierConfig,
    LabelledEpisodes,
    SupervisedPolicyNet,
    UncertaintyPolicy,
    predict_with_uncertainty,
)
from hrc_sim.agents.training import (
    VAETrainConfig,
    encode_windows,
    fit_classifier,
    fit_iteration,
    pretrain_vae,
)

__all__ = [
    "WAIT", "AgentsError", "AuxBetaVAE", "BetaVAE", "CheckpointError", "ClassifierConfig",
    "DRQNAgent", "DRQNConfig", "EncoderTuner", "EpisodeBatch", "EpisodeReplay",
    "EpsilonSchedule", "GraphError", "LabelledEpisodes", "RecurrentQNet", "STGCNBlock",
    "ShapeError", "SupervisedPolicyNet", "UncertaintyPolicy", "VAEConfig", "VAETrainConfig",
    "count_parameters", "dqn_targets", "encode_windows", "end_to_end_update", "fit_classifier",
    "fit_iteration", "load_checkpoint", "load_vae", "make_observations",
    "predict_with_uncertainty", "pretrain_vae", "save_checkpoint", "sequence_td_loss",
    "spatial_adjacency", "window_from_frames",
]
