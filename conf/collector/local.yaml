# K worker processes (TorchRL MultiAsyncCollector / MultiSyncCollector), each a batched env of B worlds
backend: local
workers: -1            # -1: cores - 1 (min 1)
envs_per_worker: 64
frames_per_batch: 2048
threads_per_worker: 1
sync: true             # true: MultiSyncCollector (reproducible); false: MultiAsyncCollector (overlaps)
init_random_frames: 0
