"""What every method's training loop is made of: the setup, acting, the replay buffers, the
networks, the shared learner, the intrinsic rewards, the curriculum, greedy evaluation, the run folder
and its summary. Imports the task (`clars.envs`), never a method or a tool."""
