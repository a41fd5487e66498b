from setuptools import find_packages, setup

package_name = 'flexarm_ros'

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
        'Shared ROS 2 layer of the flexarm nodes: topic names, QoS, message conversions, '
        'CDR codecs, the node base and its run helper, and a pytest plugin for '
        'integration tests against the nodes.'
    ),
    license='Apache-2.0',
)
