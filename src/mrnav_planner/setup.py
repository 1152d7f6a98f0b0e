from setuptools import setup

package_name = "mrnav_planner"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name] + [f"{package_name}.{sub}" for sub in ("path", "fleet", "figures")],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="mrnav maintainers",
    maintainer_email="maintainers@mrnav.dev",
    description="QOPSO path planner (quarter orbits + particle swarm optimisation): library, plan command and planner node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "planner_node = mrnav_planner.planner_node:main",
            "mrnav-goal = mrnav_planner.goal:main",
        ],
    },
)
