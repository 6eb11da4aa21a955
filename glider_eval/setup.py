from setuptools import find_packages, setup

package_name = 'glider_eval'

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
    description='Evaluation over many runs: sweeps on Dask, tuning of the baselines, summaries with confidence intervals, the comparison command (compare.sh), figures and the HTML report (report.sh).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
    },
)
