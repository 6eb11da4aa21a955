from setuptools import find_packages, setup

package_name = 'glider_mission'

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
    description='Mission engine (scenario, ocean, plant, controllers, comms, leader), comms channel node, run '
                'records, the launcher and the mission command lines.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'comms_node = glider_mission.comms_node:main',
        ],
    },
)
