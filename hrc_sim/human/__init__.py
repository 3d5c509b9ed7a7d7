"""The person: the humanoid model (:mod:`.humanoid`), its inverse kinematics (:mod:`.ik`), the
retargeting of motion capture onto it (:mod:`.retarget`), the motion data (:mod:`.mocap`) and its
playback in the scene (:mod:`.playback`)."""
