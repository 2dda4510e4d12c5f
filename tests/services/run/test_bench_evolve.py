import pytest

from services.run.bench import bench_evolve, es_overhead_ms


def test_es_overhead_is_measured():
    assert 0 < es_overhead_ms(lam=40, n=50, repeats=3) < 1000
    assert 0 < es_overhead_ms(lam=40, n=50, repeats=3, drawn_ahead=True) < 1000


@pytest.mark.ray
def test_bench_evolve_reports_rates_and_efficiency():
    report = bench_evolve(workers=2, local_candidates=2, allocation_lam=10, allocation_steps=200)
    assert report["local_evals_per_second"] > 0 and report["ray_evals_per_second"] > 0
    assert 0 < report["dispatch_efficiency"] <= 1.05
    assert report["ray_workers"] == 2
    alloc = report["allocation"]
    assert "allocation: 10 candidates × 2 episodes × 200 steps" in alloc["generation"]
    assert 0 < alloc["dispatch_efficiency"] <= 1.05
    assert (
        alloc["dispatch_efficiency"] + alloc["lost_idle_at_generation_end"] + alloc["lost_dispatch_and_transfer"]
        == pytest.approx(1.0, abs=0.02)
        or alloc["lost_dispatch_and_transfer"] == 0.0
    )
