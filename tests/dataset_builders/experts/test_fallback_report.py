import logging

from lerobot_matt.dataset_builders.experts.fallback_report import FallbackReport

LOGGER = "lerobot_matt.dataset_builders.experts.fallback_report"


def test_counts_per_kind_and_warns_once_naming_the_first_abnormal_episode(caplog) -> None:
    report = FallbackReport()
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        report.add("ep 0", {"start-relaxed": 1}, 1000)  # 0.1 per 100 decisions: normal
        report.add("ep 1", {"start-relaxed": 5, "goal-snapped": 8}, 1000)  # 1.3 per 100: abnormal
        report.add("ep 2", {"stalled": 40}, 1000)  # abnormal too, but the run has warned already
    assert report.counts == {"goal-snapped": 8, "stalled": 40, "start-relaxed": 6}
    assert report.decisions == 3000
    warnings = [r.getMessage() for r in caplog.records]
    assert len(warnings) == 1 and "ep 1" in warnings[0] and "13 in 1000" in warnings[0]


def test_a_normal_run_stays_quiet(caplog) -> None:
    report = FallbackReport()
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        for i in range(5):
            report.add(f"ep {i}", {"start-relaxed": 10}, 1000)  # exactly 1 per 100: not above
    assert not caplog.records and report.counts == {"start-relaxed": 50}
