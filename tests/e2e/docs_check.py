"""Every configuration key and generator parameter in the schema is documented in
docs/configuration.md (as Gadget-4 fails its build on an undocumented option)."""
import re

from harness import SOURCE, check

docs = (SOURCE / "docs" / "configuration.md").read_text()
# The schema's tables: the core's and the modules' (src/core, src/modules).
schema_sources = [SOURCE / "src" / "core" / "config_schema.cpp"]
schema_sources += sorted((SOURCE / "src" / "modules").rglob("*_keys.cpp"))
keys = [k for f in schema_sources for k in re.findall(r'\.path = "([a-z_.0-9]+)"', f.read_text())]
check(len(keys) > 20, f"found only {len(keys)} keys in the schema")
missing = [k for k in keys if f"`{k}`" not in docs]
check(not missing, f"undocumented keys: {missing}")
params = re.findall(r'\{"([a-z_0-9]+)",\s*KeyType', (SOURCE / "src" / "core" / "generator_schema.cpp").read_text())
params += re.findall(r'\.path = "([a-z_0-9]+)"', (SOURCE / "src" / "core" / "generator_schema.cpp").read_text())
check(params, "no generator parameters found")
missing = [p for p in set(params) if f"`{p}`" not in docs]
check(not missing, f"undocumented generator parameters: {missing}")
engine_doc = (SOURCE / "docs" / "engine.md").read_text()
# The engine's kinds (tasks/src/task_kinds.cpp) and the modules' (src/modules/*/*_kinds.cpp).
kind_sources = [SOURCE / "tasks" / "src" / "task_kinds.cpp"]
kind_sources += sorted((SOURCE / "src" / "modules").rglob("*_kinds.cpp"))
kinds = [k for f in kind_sources for k in re.findall(r'\.name = "(\w+)"', f.read_text())]
kinds += [k for f in kind_sources for k in re.findall(r'message\("(\w+)"', f.read_text())]
check(len(kinds) >= 5, f"found only {kinds} in the task kinds table")
missing = [k for k in kinds if f"`{k}`" not in engine_doc]
check(not missing, f"task kinds missing from docs/engine.md: {missing}")
print(f"ok: {len(kinds)} task kinds documented")
print(f"ok: {len(keys)} keys and {len(set(params))} generator parameters documented")
