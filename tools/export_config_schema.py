"""Write workflow/schemas/config.schema.json from the typed config model (for docs and editors).

Run after changing a model in src/qcsa/config/; tests/test_config.py checks the file is current.
"""

import json
from pathlib import Path

from qcsa.config import config_json_schema

path = Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.json"
path.write_text(json.dumps(config_json_schema(), indent=2) + "\n")
print(f"wrote {path}")
