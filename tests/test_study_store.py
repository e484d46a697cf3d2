import sqlite3
import threading

from eval.study.store import AnswerStore


def test_one_answer_per_rater_and_trial_kept_across_reopen(tmp_path):
    store = AnswerStore(tmp_path / "a.sqlite")
    assert store.add("r1", "t1", "left", 900)
    assert not store.add("r1", "t1", "right", 5)  # refused: the first answer stays
    assert store.add("r2", "t1", "equal", None)
    store.close()
    again = AnswerStore(tmp_path / "a.sqlite")
    assert [(a.rater, a.trial, a.choice, a.time_ms) for a in again.all()] == [
        ("r1", "t1", "left", 900), ("r2", "t1", "equal", None)]
    assert again.answered("r1") == {"t1"} and again.answered("nobody") == set()
    again.close()
    conn = sqlite3.connect(tmp_path / "a.sqlite")
    assert conn.execute("PRAGMA journal_mode").fetchone() == ("wal",)
    conn.close()


def test_parallel_writers_lose_nothing(tmp_path):
    store = AnswerStore(tmp_path / "a.sqlite")
    outcomes = []

    def write(rater: str) -> None:
        for k in range(40):
            outcomes.append(store.add(rater, f"t{k % 30}", "left", k))  # 10 repeats each

    threads = [threading.Thread(target=write, args=(f"r{i}",)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert outcomes.count(True) == 8 * 30 and outcomes.count(False) == 8 * 10
    rows = [(a.rater, a.trial) for a in store.all()]
    assert len(rows) == len(set(rows)) == 240
    store.close()
