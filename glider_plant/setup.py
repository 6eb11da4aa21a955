from setuptools import find_packages, setup

package_name = 'glider_plant'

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
    description='Nonlinear underwater glider plant (depth-dependent buoyancy loss, currents, energy) and the shared simulator node that owns simulated time.',
    license='Apache-2.0',
    entry_points={
        # Nodes are added here as '<x>_node = glider_plant.<x>_node:main' when they exist.
        'console_scripts': ['simulator_node = glider_plant.simulator_node:main'],
    },
)
