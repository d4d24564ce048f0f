from glob import glob

from setuptools import find_packages, setup

package_name = 'ubhand_description'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'ubhand_description': ['data/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/data', glob('ubhand_description/data/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='tendon-robots maintainers',
    maintainer_email='maintainers@tendon-robots.invalid',
    description='The UB Hand 3 and the DLR antagonistic joint as validated data, and their kinematics and dynamics models (no ROS).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ubhand_urdf = ubhand_description.core.ub_hand_urdf:main',
        ],
    },
)
