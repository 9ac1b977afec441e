# Periodic deterministic evaluation in the dynamics env (the paper's learning curves)
every_updates: 2000
n_worlds: 64
seed: 12345          # worlds of the final evaluation (same as the baselines table)
curve_seed: 777      # worlds of the periodic evaluation: curves and best-policy selection
dynamics: dynamics
failure: train        # train: failures drawn as in training; null: none; [agent, time_s]: scripted
final_n_worlds: 256
target_policy: true  # also evaluate the target (Polyak-averaged) actor: curve columns target_*
select: best         # policy.pt / eval.json: best periodic evaluation (online or target actor) or final
