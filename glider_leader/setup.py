from setuptools import find_packages, setup

package_name = 'glider_leader'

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
    description='Multi-objective leader evaluation and rotation of the formation (Section 4.3 of Lu et al., 2026) and the leader-election node.',
    license='Apache-2.0',
    entry_points={
        # Nodes are added here as '<x>_node = glider_leader.<x>_node:main' when they exist.
        'console_scripts': ['leader_node = glider_leader.leader_node:main'],
    },
)
