from setuptools import find_packages, setup

package_name = 'glider_metrics'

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
    description='The indicators of one mission run (Table 4 of Lu et al., 2026, and the diagnostics beside them), computed from the run\'s time series.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
    },
)
