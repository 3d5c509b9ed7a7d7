"""The task: packaging's phases and decisions (:mod:`.task`), the behavior tree the robot runs
(:mod:`.behavior`) and the reward models that time its skills (:mod:`.timing`)."""
