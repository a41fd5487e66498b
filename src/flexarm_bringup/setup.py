from setuptools import find_packages, setup

package_name = 'flexarm_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    python_requires='>=3.10',
    zip_safe=True,
    maintainer='flexarm developers',
    maintainer_email='flexarm-developers@example.com',
    description=(
        'Bringup for the flexarm node suite: configuration and the all-in-one runner.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = flexarm_bringup.recorder_node:main',
        ],
        # subcommands of the `flexarm` command line (flexarm_model.cli)
        'flexarm.commands': [
            'animate = flexarm_bringup.cli_animate',
            'record = flexarm_bringup.cli_record',
            'run = flexarm_bringup.cli_run',
            'study = flexarm_bringup.cli_study',
            'sweep = flexarm_bringup.cli_sweep',
        ],
        # fixtures for rclpy integration tests against the nodes (docs/testing.md)
        'pytest11': [
            'flexarm = flexarm_bringup.testing',
        ],
    },
)
