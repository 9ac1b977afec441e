"""``${new_dir:PATH}``: every process gets an output directory of its own, never one that
exists (two runs started in the same second used to share ``outputs/NAME/DATE_TIME``)."""

import multiprocessing as mp

from omegaconf import OmegaConf

from runway_rl.output_dirs import new_dir


def test_an_existing_directory_is_never_reused_and_the_answer_is_kept(tmp_path):
    base = tmp_path / "outputs" / "indoor1q" / "2026-12-21_06-17-34"
    first = new_dir(str(base))
    assert first == str(base) and base.is_dir()
    assert new_dir(str(base)) == first  # memoised: Hydra may resolve its run dir again
    other = tmp_path / "taken"
    other.mkdir()
    (other / "config.yaml").write_text("a run's file\n")
    assert new_dir(str(other)) == f"{other}_1"
    assert (other / "config.yaml").read_text() == "a run's file\n"


def _claim_after(base, barrier, out):
    barrier.wait()  # every process asks at the same moment
    out.put(new_dir(base))


def test_processes_started_together_get_one_directory_each(tmp_path):
    base = str(tmp_path / "outputs" / "run" / "2026-12-21_06-17-34")
    ctx = mp.get_context("spawn")
    barrier, out = ctx.Barrier(4), ctx.Queue()
    procs = [ctx.Process(target=_claim_after, args=(base, barrier, out)) for _ in range(4)]
    for p in procs:
        p.start()
    got = sorted(out.get(timeout=60) for _ in procs)
    for p in procs:
        p.join(timeout=60)
    assert got == sorted([base, f"{base}_1", f"{base}_2", f"{base}_3"])


def test_the_clis_run_dirs_ask_for_a_new_directory():
    from runway_rl.training.schema import REPO_DIR

    for name in ("config", "evaluate", "guide", "sitl", "export"):
        cfg = OmegaConf.load(REPO_DIR / "conf" / f"{name}.yaml")
        raw = OmegaConf.to_container(cfg.hydra.run, resolve=False)["dir"]
        assert raw.startswith("${new_dir:'outputs/") and raw.endswith("}'}"), (name, raw)
