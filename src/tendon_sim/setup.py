from setuptools import find_packages, setup

package_name = 'tendon_sim'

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
    maintainer='tendon-robots maintainers',
    maintainer_email='maintainers@tendon-robots.invalid',
    description='What only simulation needs: plant assembly, the virtual Sensoray 626 board, the plant node, and the sim-to-real diagnosis.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant = tendon_sim.nodes.plant_node:main',
            'sim2real = tendon_sim.gap.cli:main',
        ],
    },
)
