"""Print a pinned requirements list of the running environment.

Only distributions that pip itself installed are listed: the ROS wheels also
carry egg-info metadata of the ROS packages inside them (``rclpy``, ``std_srvs``,
...), whose names on PyPI are unrelated projects and must never be pinned.
"""
import importlib.metadata as md

rows = set()
for dist in md.distributions():
    if (dist.read_text("INSTALLER") or "").strip() == "pip" and dist.metadata["Name"] != "pip" and not dist.metadata["Name"].startswith("mrnav"):
        rows.add(f"{dist.metadata['Name']}=={dist.version}")
print("# Fully pinned runtime + build environment of mrnav (Python 3.11, x86_64).")
print("# Top-level inputs: requirements/runtime.in and requirements/build.in. Regenerate with 'make lock'.")
print("\n".join(sorted(rows, key=str.lower)))
