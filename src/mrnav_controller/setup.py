from glob import glob

from setuptools import setup

package_name = "mrnav_controller"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name] + [f"{package_name}.{sub}" for sub in ("network", "training", "control", "evaluation")],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/models", glob("models/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="mrnav maintainers",
    maintainer_email="maintainers@mrnav.dev",
    description="MERNN (modified Elman recurrent network) trajectory-tracking controller: network, trainer, track command and controller node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller_node = mrnav_controller.controller_node:main",
        ],
    },
)
