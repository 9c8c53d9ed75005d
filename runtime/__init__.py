"""The swarm simulator: robot model and arena (config), scenarios, the batched Taichi simulator, fitness,
trajectory logs and convenience entry points (api). See docs/runtime.md."""
