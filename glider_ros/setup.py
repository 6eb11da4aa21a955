from setuptools import find_packages, setup

package_name = 'glider_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Glider formation DMPC maintainers',
    maintainer_email='maintainers@glider-formation-dmpc.invalid',
    description='The ROS layer shared by every node: QoS profiles, topic names, parameter checks, simulated time and the node lifecycle (start-up, liveliness, shutdown); the lockstep bookkeeping and the run-wide environment variables (core, no rclpy).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
    },
)
