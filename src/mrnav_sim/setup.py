from setuptools import setup

package_name = "mrnav_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name] + [f"{package_name}.{sub}" for sub in ("model", "ros", "sim", "launch", "record", "inspect")],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="mrnav maintainers",
    maintainer_email="maintainers@mrnav.dev",
    description="Kinematic multi-robot simulator, robot model, scenario schema and bringup of mrnav.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = mrnav_sim.sim.sim_node:main",
            "mrnav-topic = mrnav_sim.inspect.cli:main",
            "mrnav-bringup = mrnav_sim.launch.bringup:cli",
        ],
    },
)
