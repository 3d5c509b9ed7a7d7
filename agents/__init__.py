"""Learning components of hrc_sim: ST-GCN beta-VAE, recurrent Q-learning, supervised baselines.

Imports torch, numpy and gymnasium spaces only (never ``hrc_sim``), so the learners can be reused
with any environment that yields (3, N, J) skeleton windows and a behavior-tree state vector.

Modules:
- :mod:`agents.graph`: skeleton tree -> ST-GCN 3-partition adjacency.
- :mod:`agents.stgcn`: ST-GCN blocks, encoder/decoder, :class:`BetaVAE` (paper eq. 1).
- :mod:`agents.aux_vae`: the VAE with an auxiliary activity classifier (paper Fig. 5).
- :mod:`agents.drqn`: recurrent Q-net, episode replay, eq. 2 targets, epsilon schedule, agent.
- :mod:`agents.supervised`: classifier baselines with bootstrap / MC-dropout uncertainty.
- :mod:`agents.end_to_end`: a downstream loss fine-tunes the encoder (:class:`EncoderTuner`).
- :mod:`agents.training`: reusable loops (VAE pretraining, encoding, DQN iterations).
- :mod:`agents.checkpoint`, :mod:`agents.errors`, :mod:`agents.sequences`: plumbing.
"""

from hrc_sim.agents.aux_vae import AuxBetaVAE, load_vae
from hrc_sim.agents.checkpoint import load_checkpoint, save_checkpoint
from hrc_sim.agents.drqn import (
    WAIT,
    DRQNAgent,
    DRQNConfig,
    EpisodeBatch,
    EpisodeReplay,
    EpsilonSchedule,
    RecurrentQNet,
    dqn_targets,
    make_observations,
    sequence_td_loss,
)
from hrc_sim.agents.end_to_end import EncoderTuner, end_to_end_update
from hrc_sim.agents.errors import AgentsError, CheckpointError, GraphError, ShapeError
from hrc_sim.agents.graph import spatial_adjacency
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
