"""What the documented commands write into a checkout (results, recorded bags) stays out of git."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_documented_output_folders_are_ignored():
    # README: `scan ... --out bags/mug`, `demo --out out`.
    ignored = {line.strip() for line in (ROOT / '.gitignore').read_text().splitlines()}
    assert {'bags/', 'out/', '.venv/'} <= ignored
