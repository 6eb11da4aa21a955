from setuptools import find_packages, setup

package_name = 'glider_dmpc'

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
    description='Per-glider formation controllers: the enhanced DMPC of Lu et al. (2026), conventional MPC and ADRC, with the node that runs one of them for one glider.',
    license='Apache-2.0',
    entry_points={
        # Nodes are added here as '<x>_node = glider_dmpc.<x>_node:main' when they exist.
        'console_scripts': ['controller_node = glider_dmpc.controller_node:main'],
    },
)
