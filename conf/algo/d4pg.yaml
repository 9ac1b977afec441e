# D4PG, paper Appendix A (authors' code: gamma 0.95^(1/2), n_steps 2, decay 0.999986)
name: d4pg
hidden: [400, 300]
activation: relu
final_init: 0.003    # output layers ~ U(+-0.003) as in DDPG; null: PyTorch default (saturated the actor)
n_atoms: 51
v_min: null        # null: -v_margin
v_max: null        # null: number of tiles
v_margin: 0.0
lr_actor: 1.0e-4
lr_critic: 1.0e-4
gamma: 0.99
n_steps: 5
target_eps: 0.001
batch_size: 256
noise_scale: 0.3333333333333333
noise_decay: 0.99998
noise_episodes: per_world
